"""Vectorized grounding: MLN x Evidence -> :class:`GroundNetwork`.

Each formula *template* is grounded as a whole, its ``+`` variables being binding
dimensions like the others (the 1,414 formulas of the affordance MLN are 5 templates).
Bindings are enumerated in chunks; every literal is grounded for the whole chunk with one
index expression and looked up in the evidence array. Clauses satisfied by evidence are
dropped, false literals removed, duplicate literals merged, tautological clauses dropped; a
grounding whose clauses all hold counts as true, one with a false clause as false (an
error if the formula is hard). Identical one-clause groundings of a formula are merged.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from mlncla.errors import GroundingLimitError, HardConstraintError
from mlncla.grounding.blocks import propagate_blocks
from mlncla.grounding.merge import merge_single_clause_factors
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


@dataclass(frozen=True)
class _TemplateJob:
    """A template and where its formulas sit in the MLN.

    ``mln.with_signature`` lays a template's formulas out contiguously, row-major over the
    ``+`` variables' domains, so the formula of a binding is
    ``first + sum_k plus_strides[k] * binding[plus_positions[k]]``.
    """

    program: FormulaProgram
    first: int
    count: int
    plus_positions: tuple[int, ...]
    plus_strides: tuple[int, ...]
    hard: bool


def _jobs(mln: MLN, evidence: Evidence) -> list[_TemplateJob]:
    jobs = []
    first = 0
    sizes = mln.template_sizes()
    for t_index, template in enumerate(mln.templates):
        program = compile_formula(template.formula, dict(template.variable_domains), evidence.index)
        positions = tuple(program.variables.index(v) for v in template.plus_variables)
        pool = [program.variable_sizes[p] for p in positions]
        strides = [int(np.prod(pool[k + 1 :], dtype=np.int64)) for k in range(len(pool))]
        count = int(np.prod(pool, dtype=np.int64))
        _check_layout(mln, first, count, sizes[t_index], template.plus_variables, evidence)
        jobs.append(_TemplateJob(program, first, count, positions, tuple(strides), template.hard))
        first += count
    return jobs


def _check_layout(
    mln: MLN, first: int, count: int, size: int, plus: tuple[str, ...], evidence: Evidence
) -> None:
    """The template's formulas must be contiguous and in expansion order (as
    ``MLN.with_signature`` makes them); the ends are checked, which catches a reordering."""
    if count != size:
        raise AssertionError("formulas are not laid out as their templates expand")
    if count == 0 or not plus:
        return
    formulas = mln.formulas
    template = formulas[first].template
    domains = dict(mln.templates[template].variable_domains)
    expected_first = tuple((v, evidence.signature.domain(domains[v]).constants[0]) for v in plus)
    expected_last = tuple((v, evidence.signature.domain(domains[v]).constants[-1]) for v in plus)
    last = formulas[first + count - 1]
    if (
        formulas[first].binding != expected_first
        or last.binding != expected_last
        or last.template != template
    ):
        raise AssertionError("formulas are not laid out as their templates expand")


def estimate_groundings(mln: MLN, evidence: Evidence) -> int:
    """Bindings x literals summed over formulas: the work :func:`ground` would do."""
    jobs = _jobs(mln.with_signature(evidence.signature), evidence)
    return sum(j.program.bindings * max(j.program.literal_count, 1) for j in jobs)


@dataclass
class _Parts:
    """Pieces of the CSR arrays, collected per chunk and concatenated at the end."""

    factor_formula: list[NDArray[np.int64]] = field(default_factory=list)
    multiplicity: list[NDArray[np.float64]] = field(default_factory=list)
    clauses_per_factor: list[NDArray[np.int64]] = field(default_factory=list)
    literals_per_clause: list[NDArray[np.int64]] = field(default_factory=list)
    literal_atom: list[NDArray[np.int64]] = field(default_factory=list)
    literal_positive: list[NDArray[np.bool_]] = field(default_factory=list)


def _cat(pieces: list[NDArray[np.generic]], dtype: type) -> NDArray[np.generic]:
    return np.concatenate(pieces).astype(dtype) if pieces else np.zeros(0, dtype=dtype)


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
    jobs = _jobs(mln, evidence)
    estimate = sum(j.program.bindings * max(j.program.literal_count, 1) for j in jobs)
    if estimate > options.max_literals:
        worst = max(range(len(jobs)), key=lambda i: jobs[i].program.bindings)
        raise GroundingLimitError(
            f"grounding would create about {estimate:,} literals, above the limit of "
            f"{options.max_literals:,} (largest: formula template {worst + 1} with "
            f"{jobs[worst].program.bindings:,} groundings)",
            hint="raise GroundingOptions(max_literals=...), add evidence, or use fewer "
            "variables per formula",
        )
    values, block_ptr, block_atoms = propagate_blocks(evidence)
    parts = _Parts()
    true_counts = np.zeros(len(mln), dtype=np.float64)
    false_counts = np.zeros(len(mln), dtype=np.float64)
    for job in jobs:
        _ground_template(mln, job, values, options, parts, true_counts, false_counts, evidence)
    clauses_per_factor = _cat(parts.clauses_per_factor, np.int64)  # type: ignore[arg-type]
    literals_per_clause = _cat(parts.literals_per_clause, np.int64)  # type: ignore[arg-type]
    network = GroundNetwork(
        mln=mln,
        index=evidence.index,
        evidence=values,
        factor_formula=_cat(parts.factor_formula, np.int64),  # type: ignore[arg-type]
        factor_multiplicity=_cat(parts.multiplicity, np.float64),  # type: ignore[arg-type]
        factor_clause_ptr=np.concatenate(([0], np.cumsum(clauses_per_factor))).astype(np.int64),
        clause_literal_ptr=np.concatenate(([0], np.cumsum(literals_per_clause))).astype(np.int64),
        literal_atom=_cat(parts.literal_atom, np.int64),  # type: ignore[arg-type]
        literal_positive=_cat(parts.literal_positive, np.bool_),  # type: ignore[arg-type]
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


@dataclass(frozen=True)
class _Layout:
    """Static facts about a program's literals, computed once per template."""

    clause_of: NDArray[np.int64]
    clause_starts: NDArray[np.int64]
    is_atom: NDArray[np.bool_]
    positive: NDArray[np.bool_]
    # literal pairs in one clause on one predicate: they may hit the same ground atom
    pairs: tuple[tuple[int, int], ...]


def _layout(program: FormulaProgram) -> _Layout:
    literals = [lit for clause in program.clauses for lit in clause]
    lengths = [len(c) for c in program.clauses]
    clause_of = np.repeat(np.arange(len(lengths)), lengths).astype(np.int64)
    pairs = tuple(
        (a, b)
        for a in range(len(literals))
        for b in range(a + 1, len(literals))
        if clause_of[a] == clause_of[b]
        and isinstance(literals[a], AtomLiteral)
        and isinstance(literals[b], AtomLiteral)
        and literals[a].predicate == literals[b].predicate  # type: ignore[union-attr]
    )
    return _Layout(
        clause_of=clause_of,
        clause_starts=np.concatenate(([0], np.cumsum(lengths)[:-1])).astype(np.int64),
        is_atom=np.array([isinstance(lit, AtomLiteral) for lit in literals], dtype=bool),
        positive=np.array([lit.positive for lit in literals], dtype=bool),
        pairs=pairs,
    )


def _ground_template(
    mln: MLN,
    job: _TemplateJob,
    values: NDArray[np.int8],
    options: GroundingOptions,
    parts: _Parts,
    true_counts: NDArray[np.float64],
    false_counts: NDArray[np.float64],
    evidence: Evidence,
) -> None:
    program = job.program
    total = program.bindings
    if total == 0:
        return
    if program.always_true:
        true_counts[job.first : job.first + job.count] += total // job.count
        return
    layout = _layout(program)
    chunk = max(1, options.chunk_literals // max(program.literal_count, 1))
    for start in range(0, total, chunk):
        stop = min(total, start + chunk)
        if program.variables:
            flat = np.arange(start, stop, dtype=np.int64)
            binding = tuple(
                np.asarray(a, dtype=np.int64)
                for a in np.unravel_index(flat, program.variable_sizes)
            )
        else:
            binding = ()
        atoms = program.literal_atoms(binding)
        n = len(atoms)
        state = np.where(layout.is_atom, values[np.maximum(atoms, 0)], -1).astype(np.int8)
        lit_true = np.where(
            layout.is_atom,
            state == layout.positive.astype(np.int8),
            program.equality_values(binding),
        )
        unknown = layout.is_atom & (state == -1)
        clause_sat = np.logical_or.reduceat(lit_true, layout.clause_starts, axis=1)
        for a, b in layout.pairs:
            same = atoms[:, a] == atoms[:, b]
            if layout.positive[a] == layout.positive[b]:
                unknown[:, b] &= ~same
            else:
                clause_sat[:, layout.clause_of[a]] |= same & unknown[:, a]
        clause_open = ~clause_sat & np.logical_or.reduceat(unknown, layout.clause_starts, axis=1)
        factor_false = (~clause_sat & ~clause_open).any(axis=1)
        factor_true = clause_sat.all(axis=1)
        formula = np.full(n, job.first, dtype=np.int64)
        for position, stride in zip(job.plus_positions, job.plus_strides, strict=True):
            formula += stride * binding[position]
        if job.hard and factor_false.any():
            row = int(np.argmax(factor_false))
            raise _hard_violation(mln, int(formula[row]), atoms[row], evidence)
        np.add.at(true_counts, formula[factor_true], 1.0)
        np.add.at(false_counts, formula[factor_false], 1.0)
        active = np.flatnonzero(~factor_false & ~factor_true)
        if len(active):
            _emit(
                parts, layout, atoms[active], unknown[active], clause_open[active], formula[active]
            )


def _emit(
    parts: _Parts,
    layout: _Layout,
    atoms: NDArray[np.int64],
    unknown: NDArray[np.bool_],
    clause_open: NDArray[np.bool_],
    formula: NDArray[np.int64],
) -> None:
    """Append the open clauses' unknown literals of undecided groundings, as CSR pieces."""
    n_clauses = clause_open.shape[1]
    keep = unknown & clause_open[:, layout.clause_of]
    rows, columns = np.nonzero(keep)
    clause_key = rows * n_clauses + layout.clause_of[columns]
    boundaries = np.flatnonzero(np.diff(clause_key)) + 1
    literals_per_clause = np.diff(np.concatenate(([0], boundaries, [len(clause_key)])))
    literal_atom = atoms[rows, columns]
    literal_positive = layout.positive[columns]
    clauses_per_factor = clause_open.sum(axis=1).astype(np.int64)
    multiplicity = np.ones(len(formula), dtype=np.float64)
    if np.all(clauses_per_factor == 1):
        literals_per_clause, literal_atom, literal_positive, formula, multiplicity = (
            merge_single_clause_factors(
                literals_per_clause, literal_atom, literal_positive, formula
            )
        )
        clauses_per_factor = np.ones(len(formula), dtype=np.int64)
    parts.factor_formula.append(formula)
    parts.multiplicity.append(multiplicity)
    parts.clauses_per_factor.append(clauses_per_factor)
    parts.literals_per_clause.append(literals_per_clause.astype(np.int64))
    parts.literal_atom.append(literal_atom)
    parts.literal_positive.append(literal_positive)


def _hard_violation(
    mln: MLN, formula_index: int, atom_row: NDArray[np.int64], evidence: Evidence
) -> HardConstraintError:
    formula = mln.formulas[formula_index]
    template = mln.templates[formula.template]
    shown = []
    for atom_id in sorted({int(a) for a in atom_row if a >= 0}):
        name = evidence.index.format_atom(atom_id)
        shown.append(name if evidence.values[atom_id] == 1 else f"!{name}")
    return HardConstraintError(
        f"evidence violates the hard formula '{format_formula(formula.formula)}': "
        f"{', '.join(shown)}",
        span=template.span,
        hint="fix the evidence, or make the formula soft by giving it a weight",
    )
