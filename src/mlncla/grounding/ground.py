"""Grounding: MLN x Evidence -> :class:`GroundNetwork`, following the evidence.

Each formula *template* is grounded as a whole, its ``+`` variables being binding
dimensions like the others (the 1,414 formulas of the affordance MLN are 5 templates).
A grounding is true unless one of its CNF clauses is unsatisfied, so for every clause
``C_j`` in turn the join of :mod:`mlncla.grounding.join` enumerates the bindings that may
leave it unsatisfied (for ``!Friends(x,y) v ...`` only the true or unknown Friends atoms);
each chunk of them is evaluated exactly (:mod:`mlncla.grounding.evaluate`) and a binding is
kept for ``C_j`` only if ``C_j`` is its *first* unsatisfied clause, so every non-true
grounding is seen exactly once. Those are false (counted; an error if the formula is hard)
or undecided (kept as factors: open clauses, unknown literals only); all others are true:

    true_count(formula) = groundings(formula) - false_count - undecided groundings.

The work follows the number of kept groundings instead of the product of the domains.
Factors are put back in binding order (first variable slowest, as a plain enumeration would
give them) and identical one-clause factors merged (:mod:`mlncla.grounding.merge`).

Merging, and who relies on what: every factor keeps one formula (``factor_formula``) and a
multiplicity, which is what learning's count matrices (PLL flip deltas, CLL world counts),
explanations and the infeasibility message read. So by default identical clauses merge
only *within* a formula (a multiplicity, exact for counts). Merging *across* formulas, as
Alchemy does (the smokers' two symmetric clauses become one, 426 instead of 804 clauses at
N = 100), is opt-in, ``GroundingOptions(merge_formulas=True)``, for inference: a merged
factor lists its (formula, multiplicity) terms, ``GroundNetwork.factor_weights`` sums them
(inference reads weights only through it), and ``GroundNetwork.merged_formulas`` tells
per-formula consumers to refuse such a network.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from mlncla.errors import GroundingLimitError, guard_memory
from mlncla.grounding.atoms import AtomSets
from mlncla.grounding.blocks import propagate_blocks
from mlncla.grounding.evaluate import Layout, evaluate, hard_violation, layout
from mlncla.grounding.jobs import TemplateJob, template_jobs
from mlncla.grounding.join import ClausePlan, enumerate_clause, plan_clause
from mlncla.grounding.merge import FactorArrays, merge_factors
from mlncla.grounding.network import GroundNetwork
from mlncla.grounding.program import FormulaProgram
from mlncla.model.evidence import MAX_GROUND_ATOMS, Evidence
from mlncla.model.mln import MLN
from mlncla.options import Flag, Integer, validate

__all__ = ["GroundingOptions", "estimate_groundings", "ground"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class GroundingOptions:
    """Knobs of :func:`ground`.

    max_literals
        Refuse (with :class:`GroundingLimitError`) when the estimated candidate groundings
        x literals over all formulas would exceed this; raise it or add evidence to go
        further. The estimate follows the evidence (see :func:`estimate_groundings`).
    max_atoms
        Refuse to build the table of ground atoms (one entry per atom of every
        predicate) when it would hold more than this; checked before it is allocated,
        where the evidence is built from databases (:func:`mlncla.infer` passes it on
        to :meth:`Evidence.from_databases <mlncla.model.Evidence.from_databases>`).
    chunk_literals
        Bindings are processed in chunks of about this many literal slots (memory bound).
    merge_formulas
        Also merge identical one-clause factors of different formulas, summing weights (as
        Alchemy does): fewer factors for inference, but per-formula counts (learning) need
        the default, ``False``. See :class:`GroundNetwork`.

    Raises
    ------
    GroundingError
        If a limit is not a positive integer.

    Examples
    --------
    >>> GroundingOptions(max_literals=10**9).max_literals
    1000000000
    """

    max_literals: int = 200_000_000
    max_atoms: int = MAX_GROUND_ATOMS
    chunk_literals: int = 4_000_000
    merge_formulas: bool = False

    def __post_init__(self) -> None:
        validate(
            self,
            max_literals=Integer(low=1),
            max_atoms=Integer(low=1),
            chunk_literals=Integer(low=1),
            merge_formulas=Flag(),
        )


def _plans(jobs: list[TemplateJob], sets: AtomSets) -> list[list[ClausePlan]]:
    return [
        [plan_clause(job.program, c, sets) for c in range(len(job.program.clauses))]
        if job.program.bindings and not job.program.always_true
        else []
        for job in jobs
    ]


def _estimates(jobs: list[TemplateJob], plans: list[list[ClausePlan]]) -> list[int]:
    """Candidate groundings x literals per template, as the joins will enumerate them."""
    return [
        round(sum(p.estimate for p in job_plans) * max(job.program.literal_count, 1))
        for job, job_plans in zip(jobs, plans, strict=True)
    ]


def estimate_groundings(mln: MLN, evidence: Evidence) -> int:
    """Candidate groundings x literals summed over formulas: the work :func:`ground` would
    do. Candidates are the bindings the evidence cannot make true, estimated from the
    evidence counts of each clause's literals (exactly the product of the domains when no
    literal is constrained by the evidence).

    Examples
    --------
    >>> from mlncla.syntax import parse_mln
    >>> mln = parse_mln("p = {A, B, C}\\nS(p)\\nF(p, p)\\n1 F(x, y) => S(y)")
    >>> estimate_groundings(mln, Evidence.from_databases(mln.signature, [], query=["S"]))
    18
    """
    jobs = template_jobs(mln.with_signature(evidence.signature), evidence)
    sets = AtomSets(evidence.values, evidence.index)
    return sum(_estimates(jobs, _plans(jobs, sets)))


@dataclass
class _Parts:
    """Pieces of the CSR arrays, collected per template and concatenated at the end."""

    factor_formula: list[NDArray[np.int64]] = field(default_factory=list)
    clauses_per_factor: list[NDArray[np.int64]] = field(default_factory=list)
    literals_per_clause: list[NDArray[np.int64]] = field(default_factory=list)
    literal_atom: list[NDArray[np.int64]] = field(default_factory=list)
    literal_positive: list[NDArray[np.bool_]] = field(default_factory=list)

    def arrays(self) -> FactorArrays:
        formula = _cat(self.factor_formula)
        return FactorArrays(
            factor_formula=formula,
            factor_multiplicity=np.ones(len(formula), dtype=np.float64),
            factor_clause_ptr=_ptr(_cat(self.clauses_per_factor)),
            clause_literal_ptr=_ptr(_cat(self.literals_per_clause)),
            literal_atom=_cat(self.literal_atom),
            literal_positive=(
                np.concatenate(self.literal_positive).astype(np.bool_)
                if self.literal_positive
                else np.zeros(0, dtype=np.bool_)
            ),
        )


def _cat(pieces: list[NDArray[np.int64]]) -> NDArray[np.int64]:
    return np.concatenate(pieces).astype(np.int64) if pieces else np.zeros(0, dtype=np.int64)


def _ptr(counts: NDArray[np.generic]) -> NDArray[np.int64]:
    return np.concatenate(([0], np.cumsum(counts))).astype(np.int64)


@guard_memory(
    "grounding",
    "lower GroundingOptions(max_literals=...) (--max-ground-literals) so that the estimate "
    "refuses it up front, add evidence, or use fewer variables per formula",
)
def ground(mln: MLN, evidence: Evidence, options: GroundingOptions | None = None) -> GroundNetwork:
    """Ground ``mln`` against ``evidence``.

    The MLN is first expanded against the evidence's signature (constants from the
    databases join open domains, so ``+`` templates and variables range over them).

    Raises
    ------
    GroundingLimitError
        If the estimated size exceeds ``options.max_literals``.
    OutOfMemoryError
        If the machine runs out of memory all the same.
    HardConstraintError
        If the evidence violates a hard formula (names the formula, its line and the
        evidence atoms at fault) or an exactly-one block.

    Examples
    --------
    >>> from mlncla.syntax import parse_database, parse_mln
    >>> mln = parse_mln("p = {A, B}\\nS(p)\\nC(p)\\n1.5 !S(x) v C(x)")
    >>> db = parse_database("S(A)\\n!S(B)\\n")
    >>> network = ground(mln, Evidence.from_databases(mln.signature, [db], query=["C"]))
    >>> network.factor_count, network.index.format_atom(int(network.literal_atom[0]))
    (1, 'C(A)')
    """
    options = options or GroundingOptions()
    mln = mln.with_signature(evidence.signature)
    jobs = template_jobs(mln, evidence)
    values, block_ptr, block_atoms = propagate_blocks(evidence)
    sets = AtomSets(values, evidence.index)
    plans = _plans(jobs, sets)
    estimates = _estimates(jobs, plans)
    estimate = sum(estimates)
    if estimate > options.max_literals:
        worst = max(range(len(jobs)), key=lambda i: estimates[i])
        raise GroundingLimitError(
            f"grounding would create about {estimate:,} literals, above the limit of "
            f"{options.max_literals:,} (largest: formula template "
            f"{jobs[worst].template + 1} with about {estimates[worst]:,} literals)",
            hint="raise GroundingOptions(max_literals=...) (mlncla infer "
            "--max-ground-literals N), add evidence, or use fewer variables per formula",
        )
    parts = _Parts()
    true_counts = np.zeros(len(mln), dtype=np.float64)
    false_counts = np.zeros(len(mln), dtype=np.float64)
    for job, job_plans in zip(jobs, plans, strict=True):
        _ground_template(
            mln, job, job_plans, sets, values, options, parts, true_counts, false_counts, evidence
        )
    factors = merge_factors(parts.arrays(), mln.hard, across_formulas=options.merge_formulas)
    network = GroundNetwork(
        mln=mln,
        index=evidence.index,
        evidence=values,
        factors=factors,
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


@dataclass
class _Kept:
    """Undecided groundings of one template, dense, until they are put in binding order."""

    atoms: list[NDArray[np.int64]] = field(default_factory=list)
    unknown: list[NDArray[np.bool_]] = field(default_factory=list)
    clause_open: list[NDArray[np.bool_]] = field(default_factory=list)
    formula: list[NDArray[np.int64]] = field(default_factory=list)
    binding: list[tuple[NDArray[np.int64], ...]] = field(default_factory=list)


def _ground_template(
    mln: MLN,
    job: TemplateJob,
    plans: list[ClausePlan],
    sets: AtomSets,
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
    per_formula = total // job.count
    named = job.formulas >= 0
    if program.always_true:
        true_counts[job.formulas[named]] += per_formula
        return
    shape = layout(program)
    chunk = max(1, options.chunk_literals // max(program.literal_count, 1))
    not_true = np.zeros(job.count, dtype=np.float64)
    kept = _Kept()
    for clause, plan in enumerate(plans):
        for binding in enumerate_clause(program, plan, sets, values, chunk):
            result = evaluate(program, shape, binding, values)
            # the binding belongs to its first unsatisfied clause: counted once
            first = ~result.clause_sat[:, clause] & result.clause_sat[:, :clause].all(axis=1)
            combination = np.zeros(len(first), dtype=np.int64)
            for position, stride in zip(job.plus_positions, job.plus_strides, strict=True):
                combination += stride * binding[position]
            rows = np.flatnonzero(first & named[combination])
            if not len(rows):
                continue
            binding = tuple(b[rows] for b in binding)
            combination = combination[rows]
            formula = job.formulas[combination]
            false = result.factor_false[rows]
            if job.hard and false.any():
                row = int(rows[np.argmax(false)])
                raise hard_violation(
                    mln, int(formula[np.argmax(false)]), result.atoms[row], evidence
                )
            false_counts += np.bincount(formula[false], minlength=len(false_counts))
            not_true += np.bincount(combination, minlength=job.count)
            active = ~false
            if active.any():
                chosen = rows[active]
                kept.atoms.append(result.atoms[chosen])
                kept.unknown.append(result.unknown[chosen])
                kept.clause_open.append(result.clause_open[chosen])
                kept.formula.append(formula[active])
                kept.binding.append(tuple(b[active] for b in binding))
    true_counts[job.formulas[named]] += (per_formula - not_true)[named]
    if kept.atoms:
        _emit(parts, shape, program, kept)


def _binding_order(
    program: FormulaProgram, bindings: list[tuple[NDArray[np.int64], ...]]
) -> NDArray[np.int64] | None:
    """The permutation that sorts the bindings (first variable slowest); None if sorted."""
    if not program.variables:
        return None
    columns = [np.concatenate([b[v] for b in bindings]) for v in range(len(program.variables))]
    if program.bindings >= 1 << 62:  # the raveled index would overflow: sort the columns
        return np.lexsort(columns[::-1]).astype(np.int64)
    key = np.zeros(len(columns[0]), dtype=np.int64)
    for column, size in zip(columns, program.variable_sizes, strict=True):
        key = key * size + column
    if np.all(key[1:] > key[:-1]):  # a plain product enumeration is already in order
        return None
    return np.argsort(key, kind="stable").astype(np.int64)


def _emit(parts: _Parts, shape: Layout, program: FormulaProgram, kept: _Kept) -> None:
    """Append the open clauses' unknown literals of undecided groundings, as CSR pieces,
    in binding order."""
    atoms = np.concatenate(kept.atoms)
    unknown = np.concatenate(kept.unknown)
    clause_open = np.concatenate(kept.clause_open)
    formula = np.concatenate(kept.formula)
    order = _binding_order(program, kept.binding)
    if order is not None:
        atoms, unknown, clause_open, formula = (
            atoms[order],
            unknown[order],
            clause_open[order],
            formula[order],
        )
    n_clauses = clause_open.shape[1]
    keep = unknown & clause_open[:, shape.clause_of]
    rows, columns_hit = np.nonzero(keep)
    clause_key = rows * n_clauses + shape.clause_of[columns_hit]
    boundaries = np.flatnonzero(np.diff(clause_key)) + 1
    literals_per_clause = np.diff(np.concatenate(([0], boundaries, [len(clause_key)])))
    parts.factor_formula.append(formula)
    parts.clauses_per_factor.append(clause_open.sum(axis=1).astype(np.int64))
    parts.literals_per_clause.append(literals_per_clause.astype(np.int64))
    parts.literal_atom.append(atoms[rows, columns_hit])
    parts.literal_positive.append(shape.positive[columns_hit])
