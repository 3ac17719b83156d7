"""Vectorized grounding: MLN x Evidence -> :class:`GroundNetwork`.

For each formula, bindings of its free variables are enumerated in chunks; every literal
is grounded for the whole chunk with one index expression and looked up in the evidence
array. Clauses satisfied by evidence are dropped, false literals removed, duplicate literals
merged, tautological clauses dropped; a grounding whose clauses are all satisfied counts as
true, one with a false clause as false (an error if the formula is hard). Identical
single-clause groundings of one formula are merged (``factor_multiplicity``).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mlncla.errors import GroundingLimitError, HardConstraintError
from mlncla.grounding.blocks import propagate_blocks
from mlncla.grounding.network import GroundNetwork
from mlncla.grounding.program import AtomLiteral, FormulaProgram, compile_formula
from mlncla.model.evidence import Evidence
from mlncla.model.mln import MLN
from mlncla.syntax.printer import format_formula

__all__ = ["GroundingOptions", "estimate_groundings", "ground"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class GroundingOptions:
    """Knobs of :func:`ground`.

    max_literals
        Refuse (with :class:`GroundingLimitError`) when bindings x literals over all
        formulas would exceed this; raise it or add evidence to go further.
    chunk_literals
        Bindings are processed in chunks of about this many literal slots (memory bound).
    """

    max_literals: int = 200_000_000
    chunk_literals: int = 4_000_000

    def __post_init__(self) -> None:
        if self.max_literals < 1 or self.chunk_literals < 1:
            raise ValueError("GroundingOptions values must be positive")


def _programs(mln: MLN, evidence: Evidence) -> list[FormulaProgram]:
    programs = []
    for f in mln.formulas:
        domains = dict(mln.templates[f.template].variable_domains)
        programs.append(compile_formula(f.formula, domains, evidence.index))
    return programs


def estimate_groundings(mln: MLN, evidence: Evidence) -> int:
    """Bindings x literals summed over formulas: the work :func:`ground` would do."""
    return sum(p.bindings * max(p.literal_count, 1) for p in _programs(mln, evidence))


@dataclass
class _Parts:
    """Pieces of the CSR arrays, collected per chunk and concatenated at the end."""

    factor_formula: list[NDArray[np.int64]]
    multiplicity: list[NDArray[np.float64]]
    clauses_per_factor: list[NDArray[np.int64]]
    literals_per_clause: list[NDArray[np.int64]]
    literal_atom: list[NDArray[np.int64]]
    literal_positive: list[NDArray[np.bool_]]


def ground(mln: MLN, evidence: Evidence, options: GroundingOptions | None = None) -> GroundNetwork:
    """Ground ``mln`` against ``evidence``.

    The MLN is first expanded against the evidence's signature (constants from the
    databases join open domains, so ``+`` templates and variables range over them).

    Raises
    ------
    GroundingLimitError
        If the estimated size exceeds ``options.max_literals``.
    HardConstraintError
        If the evidence violates a hard formula (names the formula, its line and the
        evidence atoms at fault) or an exactly-one block.
    """
    options = options or GroundingOptions()
    mln = mln.with_signature(evidence.signature)
    programs = _programs(mln, evidence)
    estimate = sum(p.bindings * max(p.literal_count, 1) for p in programs)
    if estimate > options.max_literals:
        worst = max(range(len(programs)), key=lambda i: programs[i].bindings)
        raise GroundingLimitError(
            f"grounding would create about {estimate:,} literals, above the limit of "
            f"{options.max_literals:,} (largest: formula {worst + 1} with "
            f"{programs[worst].bindings:,} groundings)",
            hint="raise GroundingOptions(max_literals=...), add evidence, or use fewer "
            "variables per formula",
        )
    values, block_ptr, block_atoms = propagate_blocks(evidence)
    parts = _Parts([], [], [], [], [], [])
    true_counts = np.zeros(len(mln), dtype=np.float64)
    false_counts = np.zeros(len(mln), dtype=np.float64)
    for formula_index, program in enumerate(programs):
        _ground_formula(
            mln, formula_index, program, values, options, parts, true_counts, false_counts, evidence
        )

    def cat(pieces: list[NDArray[np.generic]], dtype: type) -> NDArray[np.generic]:
        return np.concatenate(pieces).astype(dtype) if pieces else np.zeros(0, dtype=dtype)

    clauses_per_factor = cat(parts.clauses_per_factor, np.int64)  # type: ignore[arg-type]
    literals_per_clause = cat(parts.literals_per_clause, np.int64)  # type: ignore[arg-type]
    factor_clause_ptr = np.concatenate(([0], np.cumsum(clauses_per_factor))).astype(np.int64)
    clause_literal_ptr = np.concatenate(([0], np.cumsum(literals_per_clause))).astype(np.int64)
    network = GroundNetwork(
        mln=mln,
        index=evidence.index,
        evidence=values,
        factor_formula=cat(parts.factor_formula, np.int64),  # type: ignore[arg-type]
        factor_multiplicity=cat(parts.multiplicity, np.float64),  # type: ignore[arg-type]
        factor_clause_ptr=factor_clause_ptr,
        clause_literal_ptr=clause_literal_ptr,
        literal_atom=cat(parts.literal_atom, np.int64),  # type: ignore[arg-type]
        literal_positive=cat(parts.literal_positive, np.bool_),  # type: ignore[arg-type]
        block_ptr=block_ptr,
        block_atoms=block_atoms,
        true_counts=true_counts,
        false_counts=false_counts,
    )
    log.debug(
        "grounded %d formulas: %d factors, %d clauses, %d literals",
        len(mln),
        network.factor_count,
        network.clause_count,
        network.literal_count,
    )
    return network


def _ground_formula(
    mln: MLN,
    formula_index: int,
    program: FormulaProgram,
    values: NDArray[np.int8],
    options: GroundingOptions,
    parts: _Parts,
    true_counts: NDArray[np.float64],
    false_counts: NDArray[np.float64],
    evidence: Evidence,
) -> None:
    total = program.bindings
    if total == 0:
        return
    if program.always_true:
        true_counts[formula_index] += total
        return
    literals = [lit for clause in program.clauses for lit in clause]
    clause_of = np.repeat(
        np.arange(len(program.clauses)), [len(c) for c in program.clauses]
    ).astype(np.int64)
    clause_starts = np.concatenate(([0], np.cumsum([len(c) for c in program.clauses])[:-1]))
    is_atom = np.array([isinstance(lit, AtomLiteral) for lit in literals])
    positive = np.array([lit.positive for lit in literals])
    # Pairs of literals in one clause on the same predicate may hit the same ground atom.
    pairs = [
        (a, b)
        for a in range(len(literals))
        for b in range(a + 1, len(literals))
        if clause_of[a] == clause_of[b]
        and isinstance(literals[a], AtomLiteral)
        and isinstance(literals[b], AtomLiteral)
        and literals[a].predicate == literals[b].predicate  # type: ignore[union-attr]
    ]
    chunk = max(1, options.chunk_literals // max(len(literals), 1))
    hard = bool(mln.hard[formula_index])
    for start in range(0, total, chunk):
        stop = min(total, start + chunk)
        binding = (
            tuple(
                np.asarray(a, dtype=np.int64)
                for a in np.unravel_index(
                    np.arange(start, stop, dtype=np.int64), program.variable_sizes
                )
            )
            if program.variables
            else ()
        )
        atoms = program.literal_atoms(binding)
        if not program.variables:
            atoms = atoms[:1]
        n = len(atoms)
        state = np.where(is_atom, values[np.maximum(atoms, 0)], -1).astype(np.int8)
        equal_true = program.equality_values(binding)[:n]
        lit_true = np.where(is_atom, state == positive.astype(np.int8), equal_true)
        unknown = is_atom & (state == -1)
        clause_sat = np.logical_or.reduceat(lit_true, clause_starts, axis=1)
        for a, b in pairs:
            same = atoms[:, a] == atoms[:, b]
            if positive[a] == positive[b]:
                unknown[:, b] &= ~same
            else:
                clause_sat[:, clause_of[a]] |= same & unknown[:, a]
        clause_open = ~clause_sat & np.logical_or.reduceat(unknown, clause_starts, axis=1)
        clause_false = ~clause_sat & ~clause_open
        factor_false = clause_false.any(axis=1)
        factor_true = clause_sat.all(axis=1)
        if hard and factor_false.any():
            raise _hard_violation(
                mln, formula_index, program, atoms[np.argmax(factor_false)], evidence
            )
        true_counts[formula_index] += np.count_nonzero(factor_true)
        false_counts[formula_index] += np.count_nonzero(factor_false)
        active = np.flatnonzero(~factor_false & ~factor_true)
        if len(active) == 0:
            continue
        open_rows = clause_open[active]
        keep = unknown[active] & open_rows[:, clause_of]
        rows, columns = np.nonzero(keep)
        clause_key = rows * len(program.clauses) + clause_of[columns]
        boundaries = np.flatnonzero(np.diff(clause_key)) + 1
        literals_per_clause = np.diff(np.concatenate(([0], boundaries, [len(clause_key)])))
        lit_atom = atoms[active][rows, columns]
        lit_pos = positive[columns]
        clauses_per_factor = open_rows.sum(axis=1).astype(np.int64)
        multiplicity = np.ones(len(active), dtype=np.float64)
        if len(program.clauses) == 1 or np.all(clauses_per_factor == 1):
            clauses_per_factor, literals_per_clause, lit_atom, lit_pos, multiplicity = (
                _merge_single(literals_per_clause, lit_atom, lit_pos)
            )
        parts.factor_formula.append(np.full(len(multiplicity), formula_index, dtype=np.int64))
        parts.multiplicity.append(multiplicity)
        parts.clauses_per_factor.append(clauses_per_factor)
        parts.literals_per_clause.append(literals_per_clause.astype(np.int64))
        parts.literal_atom.append(lit_atom)
        parts.literal_positive.append(lit_pos)


def _merge_single(
    literals_per_clause: NDArray[np.int64],
    lit_atom: NDArray[np.int64],
    lit_pos: NDArray[np.bool_],
) -> tuple[
    NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_], NDArray[np.float64]
]:
    """Merge identical one-clause factors (same literal set) into one with a multiplicity."""
    n = len(literals_per_clause)
    width = int(literals_per_clause.max())
    codes = lit_atom * 2 + lit_pos.astype(np.int64)
    starts = np.concatenate(([0], np.cumsum(literals_per_clause)[:-1]))
    table = np.full((n, width), -1, dtype=np.int64)
    row = np.repeat(np.arange(n), literals_per_clause)
    column = np.arange(len(codes)) - np.repeat(starts, literals_per_clause)
    table[row, column] = codes
    table.sort(axis=1)
    unique, first, counts = np.unique(table, axis=0, return_index=True, return_counts=True)
    if len(unique) == n:
        return np.ones(n, dtype=np.int64), literals_per_clause, lit_atom, lit_pos, np.ones(n)
    order = np.sort(first)
    kept = table[order]
    counts_in_order = counts[np.argsort(first)]
    mask = kept >= 0
    sizes = mask.sum(axis=1).astype(np.int64)
    flat = kept[mask]
    return (
        np.ones(len(order), dtype=np.int64),
        sizes,
        flat // 2,
        (flat % 2).astype(bool),
        counts_in_order.astype(np.float64),
    )


def _hard_violation(
    mln: MLN,
    formula_index: int,
    program: FormulaProgram,
    atom_row: NDArray[np.int64],
    evidence: Evidence,
) -> HardConstraintError:
    formula = mln.formulas[formula_index]
    template = mln.templates[formula.template]
    atoms = sorted({evidence.index.format_atom(int(a)) for a in atom_row if a >= 0})
    shown = []
    for name in atoms:
        pred, rest = name.split("(", 1)
        atom_id = evidence.index.atom_id(pred, tuple(rest[:-1].split(",")) if rest[:-1] else ())
        shown.append(name if evidence.values[atom_id] == 1 else f"!{name}")
    return HardConstraintError(
        f"evidence violates the hard formula '{format_formula(template.formula)}': "
        f"{', '.join(shown)}",
        span=template.span,
        hint="fix the evidence, or make the formula soft by giving it a weight",
    )
