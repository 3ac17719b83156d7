"""The pseudo-likelihood's flip deltas streamed from the join, in bounded memory.

PLL needs, for every ground atom a and formula i, Delta_{a,i} = n_i(x with a flipped) -
n_i(x) in the training world x. A grounding F = C_1 ^ ... ^ C_m changes truth when one
atom a is flipped only if one of its clauses has its true literals on at most one ground
literal: F true -> false needs a clause whose only true ground literal is on a, and
F false -> true needs a false clause, with no true literal at all. A grounding whose every
clause has true literals on two different ground atoms (or a true equality and another
true literal) keeps its truth under every single flip and contributes nothing, whatever
the weights: those groundings (nearly all of a relational model's) are never enumerated.

For clause C_k, let P be the exact set of its literals that are true in a binding; P is
either empty, one literal j, or several literals of one predicate and sign that ground to
the same atom (so their arguments unify, with most general unifier theta_P). The bindings
with that true set lie in

    S_{k,j} = N(C_k \\ {j}),        S_{k,P} = N((C_k \\ P) theta_P)

where N(C) are the bindings that leave C unsatisfied, enumerated by the join of
:mod:`mlncla.grounding.join` against the training world as evidence (the sparse true atoms
of the negated literals drive it; a unified variable is not enumerated at all). Every
binding is kept once: for the first clause whose true literals lie on one ground literal,
in the set of exactly its true literals (no true literal: the set of the clause's first
literal). Each chunk of kept bindings is evaluated with each of its atoms flipped, as
:func:`mlncla.learning.flips_reference.network_flips` does on a whole network. Memory is a
chunk of bindings plus the non-zero deltas (summed per atom and formula as they come);
work follows the candidate bindings, which the limit counts before anything is enumerated.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from mlncla.errors import GroundingLimitError
from mlncla.grounding.atoms import AtomSets
from mlncla.grounding.jobs import TemplateJob, template_jobs
from mlncla.grounding.join import ClausePlan, enumerate_clause, plan_clause
from mlncla.grounding.program import AtomLiteral, EqualityLiteral, FormulaProgram
from mlncla.learning.flips_reference import Pieces, violated
from mlncla.model.evidence import Evidence
from mlncla.model.mln import MLN

__all__ = ["streamed_flips", "streamed_work"]

Literal = AtomLiteral | EqualityLiteral
Entries = tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]


# per variable of a program: its variable in a sub-program (or -1) and else its constant
Substitution = tuple[tuple[int, int], ...]


@dataclass(frozen=True)
class _Pattern:
    """The bindings of clause ``clause`` whose true literals are exactly ``columns``
    (``empty_too``: or none), enumerated with ``plan`` over the sub-clause ``program``
    whose variables ``substitution`` maps the program's to."""

    clause: int
    columns: tuple[int, ...]
    empty_too: bool
    program: FormulaProgram
    plan: ClausePlan
    substitution: Substitution

    def bindings(self, binding: tuple[NDArray[np.int64], ...]) -> tuple[NDArray[np.int64], ...]:
        """The program's bindings of a chunk of the sub-program's."""
        n = len(binding[0]) if binding else 1
        return tuple(
            binding[v] if v >= 0 else np.full(n, c, dtype=np.int64) for v, c in self.substitution
        )


def _unifier(
    program: FormulaProgram, chosen: list[Literal]
) -> tuple[Substitution, list[int]] | None:
    """The most general substitution under which the literals ground to one atom, and
    the program's variables that stay (None if they never can: two different constants)."""
    literals = [lit for lit in chosen if isinstance(lit, AtomLiteral)]
    if len(literals) != len(chosen):
        raise AssertionError("only atom literals are unified")
    parent = list(range(len(program.variables)))
    constant: dict[int, int] = {}

    def root(v: int) -> int:
        while parent[v] != v:
            v = parent[v]
        return v

    head = literals[0]
    for other in literals[1:]:
        pairs = zip(head.variables, head.constants, other.variables, other.constants, strict=True)
        for v1, c1, v2, c2 in pairs:
            if v1 < 0 and v2 < 0:
                if c1 != c2:
                    return None
            elif v1 >= 0 and v2 >= 0:
                r1, r2 = root(v1), root(v2)
                if r1 != r2:
                    parent[r2] = r1
                    if r2 in constant:
                        if constant.setdefault(r1, constant[r2]) != constant[r2]:
                            return None
                        del constant[r2]
            else:
                r, c = (root(v1), c2) if v1 >= 0 else (root(v2), c1)
                if constant.setdefault(r, c) != c:
                    return None
    kept = [v for v in range(len(parent)) if root(v) == v and v not in constant]
    position = {v: i for i, v in enumerate(kept)}
    return (
        tuple(
            (position[root(v)], -1) if root(v) in position else (-1, constant[root(v)])
            for v in range(len(parent))
        ),
        kept,
    )


def _substitute(lit: Literal, substitution: Substitution) -> Literal:
    if isinstance(lit, AtomLiteral):
        pairs = [
            substitution[v] if v >= 0 else (-1, c)
            for v, c in zip(lit.variables, lit.constants, strict=True)
        ]
        return replace(
            lit,
            variables=tuple(v for v, _ in pairs),
            constants=tuple(max(c, 0) for _, c in pairs),
        )
    left = substitution[lit.left_variable] if lit.left_variable >= 0 else (-1, lit.left_constant)
    right = (
        substitution[lit.right_variable] if lit.right_variable >= 0 else (-1, lit.right_constant)
    )
    return EqualityLiteral(left[0], left[1], right[0], right[1], lit.positive)


def _groups(
    program: FormulaProgram, clause: tuple[Literal, ...], members: list[int]
) -> list[tuple[int, ...]]:
    """The sets of at least two ``members`` (literals of one predicate and sign) that are
    pairwise unifiable: grown one literal at a time, so that the literals an existential
    expands to (``R(x, A) v R(x, B) v ...``, never one atom) cost their pairs, not their
    subsets."""
    pairs = {
        (a, b)
        for a, b in itertools.combinations(members, 2)
        if _unifier(program, [clause[a], clause[b]]) is not None
    }
    out: list[tuple[int, ...]] = []

    def grow(group: tuple[int, ...], after: int) -> None:
        for position in range(after, len(members)):
            other = members[position]
            if all((i, other) in pairs for i in group):
                bigger = (*group, other)
                if len(bigger) >= 2:
                    out.append(bigger)
                grow(bigger, position + 1)

    grow((), 0)
    return out


def _patterns(program: FormulaProgram, sets: AtomSets) -> list[_Pattern]:
    """Every (clause, true set) the enumeration visits, with its sub-clause planned."""
    out = []
    first = 0
    identity = tuple((v, -1) for v in range(len(program.variables)))
    everything = list(range(len(program.variables)))
    for k, clause in enumerate(program.clauses):
        candidates: list[tuple[tuple[int, ...], Substitution, list[int]]] = [
            ((j,), identity, everything) for j in range(len(clause))
        ]
        classes: dict[tuple[str, bool], list[int]] = {}
        for i, lit in enumerate(clause):
            if isinstance(lit, AtomLiteral):
                classes.setdefault((lit.predicate, lit.positive), []).append(i)
        for members in classes.values():
            for group in _groups(program, clause, members):
                found = _unifier(program, [clause[i] for i in group])
                if found is not None:
                    candidates.append((group, *found))
        for local, substitution, kept in candidates:
            rest = [
                _substitute(lit, substitution) for i, lit in enumerate(clause) if i not in local
            ]
            sub = FormulaProgram(
                tuple(program.variables[v] for v in kept),
                tuple(program.variable_sizes[v] for v in kept),
                (tuple(rest),),
                always_true=False,
            )
            columns = tuple(first + i for i in local)
            plan = plan_clause(sub, 0, sets)
            out.append(_Pattern(k, columns, local == (0,), sub, plan, substitution))
        first += len(clause)
    return out


def _lit_truth(
    program: FormulaProgram, binding: tuple[NDArray[np.int64], ...], values: NDArray[np.int8]
) -> tuple[NDArray[np.int64], NDArray[np.bool_], NDArray[np.bool_]]:
    """Per binding row: atom of each literal (-1 for equalities), the literal's truth in
    the world, and which literals are atoms."""
    literals = [lit for clause in program.clauses for lit in clause]
    is_atom = np.array([isinstance(lit, AtomLiteral) for lit in literals], dtype=bool)
    positive = np.array([lit.positive for lit in literals], dtype=bool)
    atoms = program.literal_atoms(binding)
    truth = np.where(
        is_atom, (values[np.maximum(atoms, 0)] == 1) == positive, program.equality_values(binding)
    )
    return atoms, truth, is_atom


def _on_one_literal(keys: NDArray[np.int64], truth: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Per row, whether the true literals (columns) all ground to one key (or none is true)."""
    big = np.iinfo(np.int64).max
    low = np.where(truth, keys, big).min(axis=1)
    high = np.where(truth, keys, -big).max(axis=1)
    return np.asarray(~truth.any(axis=1) | (low == high), dtype=np.bool_)


def _chunk_flips(
    job: TemplateJob,
    pattern: _Pattern,
    binding: tuple[NDArray[np.int64], ...],
    values: NDArray[np.int8],
    mln: MLN,
    pinned: NDArray[np.bool_],
) -> Entries:
    """The (atom, formula, delta) entries of the chunk's bindings that belong to
    ``pattern``, and the atoms they pin (added to ``pinned``)."""
    program = job.program
    combination = np.zeros(len(binding[0]) if binding else 1, dtype=np.int64)
    for position, stride in zip(job.plus_positions, job.plus_strides, strict=True):
        combination += stride * binding[position]
    formula = job.formulas[combination]
    atoms, truth, is_atom = _lit_truth(program, binding, values)
    # an equality's key is its own column: never the same ground literal as another
    keys = np.where(is_atom, atoms, -2 - np.arange(atoms.shape[1]))
    lengths = [len(c) for c in program.clauses]
    starts = np.concatenate(([0], np.cumsum(lengths)[:-1])).astype(np.int64)
    own = list(range(starts[pattern.clause], starts[pattern.clause] + lengths[pattern.clause]))
    exact = truth[:, own].sum(axis=1) == len(pattern.columns)
    exact &= truth[:, list(pattern.columns)].all(axis=1)
    if pattern.empty_too:
        exact |= ~truth[:, own].any(axis=1)
    keep = exact & (formula >= 0)
    for k in range(pattern.clause):  # an earlier clause that qualifies owns the binding
        cols = slice(starts[k], starts[k] + lengths[k])
        keep &= ~_on_one_literal(keys[:, cols], truth[:, cols])
    rows = np.flatnonzero(keep)
    atoms, truth, formula = atoms[rows], truth[rows], formula[rows]
    before = np.logical_or.reduceat(truth, starts, axis=1).all(axis=1)
    if job.hard and not before.all():
        raise violated(mln, int(formula[np.argmin(before)]))
    found_atoms, found_formulas, found_deltas = [], [], []
    for c in np.flatnonzero(is_atom):
        atom = atoms[:, c]
        same = atoms == atom[:, None]
        first = ~same[:, :c].any(axis=1)  # each distinct atom of a grounding once
        after = np.logical_or.reduceat(truth ^ same, starts, axis=1).all(axis=1)
        change = after.astype(np.int64) - before
        hit = first & (change != 0)
        if job.hard:
            pinned[atom[hit & (change < 0)]] = True
            continue
        found_atoms.append(atom[hit])
        found_formulas.append(formula[hit])
        found_deltas.append(change[hit].astype(np.float64))
    if not found_atoms:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0)
    return np.concatenate(found_atoms), np.concatenate(found_formulas), np.concatenate(found_deltas)


def _summed(parts: list[Entries], n_formulas: int) -> Entries:
    """One piece of the entries, duplicates (atom, formula) summed and zeros dropped."""
    atom = np.concatenate([p[0] for p in parts])
    key = atom * n_formulas + np.concatenate([p[1] for p in parts])
    unique, inverse = np.unique(key, return_inverse=True)
    total = np.bincount(inverse, weights=np.concatenate([p[2] for p in parts]))
    nonzero = total != 0
    unique = unique[nonzero]
    return unique // n_formulas, unique % n_formulas, total[nonzero]


def streamed_work(mln: MLN, world: Evidence) -> int:
    """Candidate bindings x literals the streamed enumeration of ``mln`` would evaluate in
    the fully observed ``world`` (what ``max_literals`` bounds), before anything is
    enumerated.

    Examples
    --------
    >>> from mlncla.learning.data import training_worlds
    >>> from mlncla.syntax import parse_database, parse_mln
    >>> mln = parse_mln("p = {A, B}\\nS(p)\\nC(p)\\n1.5 !S(x) v C(x)\\n")
    >>> world = training_worlds(mln, [parse_database("S(A)\\nC(A)\\n")])[0]
    >>> streamed_work(mln.with_signature(world.signature), world)  # x = A and x = B, 2 literals
    4
    """
    jobs = template_jobs(mln.with_signature(world.signature), world)
    sets = AtomSets(world.values, world.index)
    return sum(_job_work(job, _job_patterns(job, sets)) for job in jobs)


def _job_patterns(job: TemplateJob, sets: AtomSets) -> list[_Pattern]:
    if not job.program.bindings or job.program.always_true:
        return []
    return _patterns(job.program, sets)


def _job_work(job: TemplateJob, patterns: list[_Pattern]) -> int:
    return round(sum(p.plan.estimate for p in patterns) * max(job.program.literal_count, 1))


def streamed_flips(
    mln: MLN, world: Evidence, *, max_literals: int, chunk_literals: int
) -> tuple[Pieces, NDArray[np.bool_]]:
    """The sparse Delta's (atom, formula, delta) entries of the fully observed ``world``,
    one piece per formula template, and the atoms pinned by hard formulas.

    Raises
    ------
    GroundingLimitError
        If the candidate bindings x literals to evaluate exceed ``max_literals``.
    HardConstraintError
        If the world violates a hard formula.
    """
    expanded = mln.with_signature(world.signature)
    if len(expanded) != len(mln):
        raise AssertionError("the MLN must be expanded against the world's signature")
    jobs = template_jobs(expanded, world)
    sets = AtomSets(world.values, world.index)
    patterns = [_job_patterns(job, sets) for job in jobs]
    work = [_job_work(job, p) for job, p in zip(jobs, patterns, strict=True)]
    if sum(work) > max_literals:
        worst = max(range(len(jobs)), key=lambda i: work[i])
        raise GroundingLimitError(
            f"generative learning would evaluate about {sum(work):,} ground literals, above "
            f"the limit of {max_literals:,} (largest: formula template "
            f"{jobs[worst].template + 1} with about {work[worst]:,})",
            hint="raise LearningOptions(max_ground_literals=...) (mlncla learn "
            "--max-ground-literals N), or use fewer variables per formula",
        )
    pinned = np.zeros(world.index.size, dtype=bool)
    pieces: Pieces = []
    for job, job_patterns in zip(jobs, patterns, strict=True):
        chunk = max(1, chunk_literals // max(job.program.literal_count, 1))
        parts: list[Entries] = []
        held, bound = 0, chunk_literals
        for pattern in job_patterns:
            for binding in enumerate_clause(
                pattern.program, pattern.plan, sets, world.values, chunk
            ):
                found = _chunk_flips(
                    job, pattern, pattern.bindings(binding), world.values, expanded, pinned
                )
                parts.append(found)
                held += len(found[0])
                if held > bound:  # sum what is held: memory follows the output
                    parts = [_summed(parts, len(mln))]
                    held = len(parts[0][0])
                    bound = max(chunk_literals, 2 * held)  # each entry summed O(1) times
        if held:
            atom, formula, delta = _summed(parts, len(mln))
            # int32 ids, float32 deltas (small integers: exact) halve what the pieces hold
            pieces.append(
                (atom.astype(np.int32), formula.astype(np.int32), delta.astype(np.float32))
            )
    return pieces, pinned
