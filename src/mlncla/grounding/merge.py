"""Merging identical one-clause factors: one factor with a multiplicity (or a weight sum).

A factor left with a single open clause is just a weighted ground clause, so identical
ones can be merged. ``P(x) v P(y)`` at x, y = A, B and B, A gives the same clause twice:
one factor of multiplicity 2. With ``across_formulas`` (Alchemy's behaviour) identical
clauses of *different* formulas merge too, e.g. the smokers' ``!F(a,b) v !S(a) v S(b)``
and ``!F(b,a) v S(b) v !S(a)`` given ``F(a,b)`` and ``F(b,a)``: the merged factor keeps
its *terms*, the (formula, multiplicity) pairs whose weights add up to its weight, so the
split per formula is never lost. Hard clauses merge only with hard clauses. Like Alchemy,
this mode also folds a soft negative unit clause into the positive one, since
``exp(w [!A]) = exp(w) exp(-w [A])`` and the constant cancels from every probability: the
term gets multiplicity -1. (The smokers model at N = 100 / 1000 / 3000 then keeps exactly
Alchemy's 426 / 3,958 / 11,758 clauses.)

Factors keep the order of their first occurrence; multi-clause factors are never merged,
but a clause repeated within one factor (``P(x) ^ P(y)`` at x = y) is kept once first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["FactorArrays", "merge_factors"]


@dataclass(frozen=True)
class FactorArrays:
    """Factors as CSR arrays; ``term_*`` are set only when formulas were merged."""

    factor_formula: NDArray[np.int64]
    factor_multiplicity: NDArray[np.float64]
    factor_clause_ptr: NDArray[np.int64]
    clause_literal_ptr: NDArray[np.int64]
    literal_atom: NDArray[np.int64]
    literal_positive: NDArray[np.bool_]
    factor_term_ptr: NDArray[np.int64] | None = None
    term_formula: NDArray[np.int64] | None = None
    term_multiplicity: NDArray[np.float64] | None = None


def _ptr(counts: NDArray[np.int64]) -> NDArray[np.int64]:
    return np.concatenate(([0], np.cumsum(counts))).astype(np.int64)


def _members(ptr: NDArray[np.int64], rows: NDArray[np.int64]) -> NDArray[np.int64]:
    counts = ptr[rows + 1] - ptr[rows]
    total = int(counts.sum())
    starts = np.repeat(ptr[rows], counts)
    return (starts + np.arange(total) - np.repeat(_ptr(counts)[:-1], counts)).astype(np.int64)


def _clause_table(
    factors: FactorArrays, clause: NDArray[np.int64], lead: NDArray[np.int64]
) -> NDArray[np.int64]:
    """One row per clause: ``lead``, then its literal codes sorted, padded with -1."""
    lengths = factors.clause_literal_ptr[clause + 1] - factors.clause_literal_ptr[clause]
    width = int(lengths.max()) if len(lengths) else 0
    codes = factors.literal_atom * 2 + factors.literal_positive.astype(np.int64)
    table = np.full((len(clause), width + 1), -1, dtype=np.int64)
    row = np.repeat(np.arange(len(clause)), lengths)
    literal = _members(factors.clause_literal_ptr, clause)
    column = np.arange(len(literal)) - np.repeat(_ptr(lengths)[:-1], lengths)
    table[row, column + 1] = codes[literal]
    table[:, 1:].sort(axis=1)
    table[:, 0] = lead
    return table


def _groups(table: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Rows sorted (stably) and the group of each sorted row; equal rows share a group."""
    order = np.lexsort(table.T[::-1])
    ordered = table[order]
    starts = np.concatenate(([True], np.any(ordered[1:] != ordered[:-1], axis=1)))
    return order, np.cumsum(starts) - 1


def _dedupe_clauses(factors: FactorArrays) -> FactorArrays:
    """Drop a clause that repeats an earlier clause of the same factor."""
    counts = np.diff(factors.factor_clause_ptr)
    multi = np.flatnonzero(counts > 1)
    if not len(multi):
        return factors
    clause = _members(factors.factor_clause_ptr, multi)
    owner = np.repeat(multi, counts[multi])
    order, group = _groups(_clause_table(factors, clause, owner))
    repeated = np.zeros(len(clause), dtype=bool)
    repeated[order[1:]] = group[1:] == group[:-1]
    if not repeated.any():
        return factors
    keep = np.ones(len(factors.clause_literal_ptr) - 1, dtype=bool)
    keep[clause[repeated]] = False
    kept_clauses = np.flatnonzero(keep)
    literals = _members(factors.clause_literal_ptr, kept_clauses)
    clause_factor = np.repeat(np.arange(len(counts)), counts)
    return FactorArrays(
        factor_formula=factors.factor_formula,
        factor_multiplicity=factors.factor_multiplicity,
        factor_clause_ptr=_ptr(np.bincount(clause_factor[keep], minlength=len(counts))),
        clause_literal_ptr=_ptr(np.diff(factors.clause_literal_ptr)[kept_clauses]),
        literal_atom=factors.literal_atom[literals],
        literal_positive=factors.literal_positive[literals],
    )


def _fold_negative_units(factors: FactorArrays, formula_hard: NDArray[np.bool_]) -> FactorArrays:
    """Soft unit clauses ``!A`` (weight w) -> ``A`` with the multiplicity negated."""
    clauses = np.diff(factors.factor_clause_ptr)
    first_clause = factors.factor_clause_ptr[:-1]
    lengths = np.zeros(len(clauses), dtype=np.int64)
    single = clauses == 1
    start = factors.clause_literal_ptr[first_clause[single]]
    lengths[single] = factors.clause_literal_ptr[first_clause[single] + 1] - start
    unit = np.flatnonzero(single)[lengths[single] == 1]
    literal = factors.clause_literal_ptr[factors.factor_clause_ptr[unit]]
    flip = ~factors.literal_positive[literal] & ~formula_hard[factors.factor_formula[unit]]
    if not flip.any():
        return factors
    positive = factors.literal_positive.copy()
    positive[literal[flip]] = True
    multiplicity = factors.factor_multiplicity.copy()
    multiplicity[unit[flip]] *= -1.0
    return FactorArrays(
        factor_formula=factors.factor_formula,
        factor_multiplicity=multiplicity,
        factor_clause_ptr=factors.factor_clause_ptr,
        clause_literal_ptr=factors.clause_literal_ptr,
        literal_atom=factors.literal_atom,
        literal_positive=positive,
    )


def merge_factors(
    factors: FactorArrays, formula_hard: NDArray[np.bool_], *, across_formulas: bool = False
) -> FactorArrays:
    """Merge identical one-clause factors (per formula, or across formulas of equal
    hardness), summing multiplicities; factors keep their first occurrence's place."""
    factors = _dedupe_clauses(factors)
    if across_formulas:
        factors = _fold_negative_units(factors, formula_hard)
    n = len(factors.factor_formula)
    clauses = np.diff(factors.factor_clause_ptr)
    single = np.flatnonzero(clauses == 1)
    target = np.arange(n, dtype=np.int64)  # the kept factor each factor merges into
    if len(single) > 1:
        formula = factors.factor_formula[single]
        lead = formula_hard[formula].astype(np.int64) if across_formulas else formula
        table = _clause_table(factors, factors.factor_clause_ptr[single], lead)
        # lexsort is stable, so each group's first row is its earliest factor
        order, group = _groups(table)
        starts = np.concatenate(([True], group[1:] != group[:-1]))
        first = single[order[starts]]
        target[single[order]] = first[group]
    kept = np.flatnonzero(target == np.arange(n))
    if len(kept) == n and not across_formulas:
        return factors
    position = np.full(n, -1, dtype=np.int64)
    position[kept] = np.arange(len(kept))
    clause_ids = _members(factors.factor_clause_ptr, kept)
    literal_ids = _members(factors.clause_literal_ptr, clause_ids)
    into = position[target]
    clause_lengths = np.diff(factors.clause_literal_ptr)[clause_ids]
    clause_ptr = _ptr(clauses[kept])
    literal_ptr = _ptr(clause_lengths)
    literal_atom = factors.literal_atom[literal_ids]
    literal_positive = factors.literal_positive[literal_ids]
    if not across_formulas:
        multiplicity = np.bincount(into, weights=factors.factor_multiplicity, minlength=len(kept))
        return FactorArrays(
            factor_formula=factors.factor_formula[kept],
            factor_multiplicity=multiplicity.astype(np.float64),
            factor_clause_ptr=clause_ptr,
            clause_literal_ptr=literal_ptr,
            literal_atom=literal_atom,
            literal_positive=literal_positive,
        )
    # one term per distinct (kept factor, formula), ordered by factor then formula
    n_formulas = len(formula_hard)
    terms, inverse = np.unique(into * n_formulas + factors.factor_formula, return_inverse=True)
    term_multiplicity = np.bincount(inverse.reshape(-1), weights=factors.factor_multiplicity)
    term_formula = (terms % n_formulas).astype(np.int64)
    term_ptr = _ptr(np.bincount(terms // n_formulas, minlength=len(kept)).astype(np.int64))
    lead = term_ptr[:-1]
    return FactorArrays(
        factor_formula=term_formula[lead],
        factor_multiplicity=term_multiplicity[lead].astype(np.float64),
        factor_clause_ptr=clause_ptr,
        clause_literal_ptr=literal_ptr,
        literal_atom=literal_atom,
        literal_positive=literal_positive,
        factor_term_ptr=term_ptr,
        term_formula=term_formula,
        term_multiplicity=term_multiplicity.astype(np.float64),
    )
