"""Join-based enumeration of the bindings that can leave a clause unsatisfied.

Evidence drops a ground clause as soon as one of its literals is true, so the only
bindings of a clause ``C = l_1 v ... v l_k`` worth grounding are

    N(C) = { b : no l_i(b) is true under the evidence } = U_1 |><| ... |><| U_k,
    U_i  = { arguments of the atoms of l_i's predicate whose value does not make l_i true }

(a natural join on shared variables). For a closed-world ``!Friends(x, y)``, ``U`` is the
*true* Friends atoms, some 5 N of the N^2. A literal whose ``U`` is smaller than all the
atoms it could name is *selective*; the others (open-world predicates) constrain nothing
and are left to the evaluation. The planner orders the selective literals so that the
estimated work (atoms read + rows produced at every step) is least: the first one
enumerates its ``U``, later ones are hash joins (sort + ``searchsorted``) on the variables
bound so far, or filters when all their variables are bound; the variables no selective
literal covers are bound last by a product over their domains. Every step runs in chunks
of bounded size. The result is a superset of ``N(C)`` without duplicates (equality
literals and tautologies are decided by the exact evaluation that follows), so the work
follows the number of kept clauses, not the product of the domains.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mlncla.grounding.atoms import AtomSets, Columns
from mlncla.grounding.program import AtomLiteral, EqualityLiteral, FormulaProgram

__all__ = ["ClausePlan", "enumerate_clause", "plan_clause"]

_EXHAUSTIVE = 6  # plans over at most this many selective literals try every order
_KEY_LIMIT = 1 << 62  # join keys are raveled bound-variable tuples in int64


def _literal_variables(lit: AtomLiteral | EqualityLiteral) -> tuple[int, ...]:
    if isinstance(lit, AtomLiteral):
        found = [v for v in lit.variables if v >= 0]
    else:
        found = [v for v in (lit.left_variable, lit.right_variable) if v >= 0]
    return tuple(dict.fromkeys(found))


@dataclass(frozen=True)
class _Step:
    """Bind variables by a join with literal ``column`` or a product over ``variable``'s
    domain, then apply ``filters`` (literal columns whose variables are now all bound)."""

    column: int  # -1 for a product step
    variable: int  # -1 for a join step
    filters: tuple[int, ...]


@dataclass(frozen=True)
class ClausePlan:
    """How to enumerate the candidate bindings of one clause; ``empty`` when a literal is
    true for every binding (nothing to ground) and ``estimate`` the expected candidates."""

    steps: tuple[_Step, ...]
    empty: bool
    estimate: float


def plan_clause(program: FormulaProgram, clause: int, sets: AtomSets) -> ClausePlan:
    """Plan the enumeration of ``clause`` (its index in ``program.clauses``)."""
    literals = [lit for c in program.clauses for lit in c]
    first = sum(len(c) for c in program.clauses[:clause])
    columns = range(first, first + len(program.clauses[clause]))
    sizes = program.variable_sizes
    variables = {col: _literal_variables(literals[col]) for col in columns}
    selectivity: dict[int, float] = {}
    selective: list[int] = []
    for col in columns:
        lit = literals[col]
        if not isinstance(lit, AtomLiteral):
            continue
        named = math.prod(
            sizes[v] if v >= 0 else 1 for v in lit.variables
        )  # argument positions, repeated variables counted twice
        unsatisfied = sets.unsatisfied_count(lit)
        if unsatisfied == 0:
            return ClausePlan((), empty=True, estimate=0.0)
        if unsatisfied < named and variables[col]:
            selective.append(col)
            selectivity[col] = unsatisfied / named
    equalities = [c for c in columns if isinstance(literals[c], EqualityLiteral)]
    orders: Sequence[tuple[int, ...]]
    if len(selective) <= _EXHAUSTIVE:
        orders = list(itertools.permutations(selective))
    else:
        orders = [_greedy(selective, variables, selectivity, sizes)]
    best: tuple[float, tuple[_Step, ...], float] | None = None
    for order in orders:
        cost, steps, estimate = _simulate(
            order, variables, selectivity, sizes, equalities, len(sizes)
        )
        if best is None or cost < best[0]:
            best = (cost, steps, estimate)
    assert best is not None
    return ClausePlan(best[1], empty=False, estimate=best[2])


def _greedy(
    selective: list[int],
    variables: dict[int, tuple[int, ...]],
    selectivity: dict[int, float],
    sizes: tuple[int, ...],
) -> tuple[int, ...]:
    """Long clauses: repeatedly take the literal that adds the fewest rows."""
    bound: set[int] = set()
    order: list[int] = []
    left = list(selective)
    while left:

        def growth(col: int) -> float:
            new = [v for v in variables[col] if v not in bound]
            return selectivity[col] * math.prod(sizes[v] for v in new)

        pick = min(left, key=growth)
        order.append(pick)
        left.remove(pick)
        bound.update(variables[pick])
    return tuple(order)


def _simulate(
    order: tuple[int, ...],
    variables: dict[int, tuple[int, ...]],
    selectivity: dict[int, float],
    sizes: tuple[int, ...],
    equalities: list[int],
    n_variables: int,
) -> tuple[float, tuple[_Step, ...], float]:
    """Estimated cost, steps and candidate count of one join order (independent columns)."""
    bound: set[int] = set()
    applied: set[int] = set()
    rows = 1.0
    unfiltered = 1.0  # candidates if no filter removed anything: the size estimate
    cost = 0.0
    steps: list[_Step] = []

    def filters() -> tuple[int, ...]:
        nonlocal rows
        ready = [
            c
            for c in (*order, *equalities)
            if c not in applied and all(v in bound for v in variables[c])
        ]
        for c in ready:
            applied.add(c)
            rows *= selectivity.get(c, 1.0)
        return tuple(c for c in ready if c in selectivity or c in equalities)

    for col in order:
        if col in applied:
            continue
        new = [v for v in variables[col] if v not in bound]
        domain = math.prod(sizes[v] for v in variables[col])
        key_space = math.prod(sizes[v] for v in variables[col] if v in bound)
        if key_space >= _KEY_LIMIT:
            continue  # too many bound values to ravel into a join key: filter it later
        members = selectivity[col] * domain
        grow = members / max(key_space, 1)
        cost += members + rows * grow
        rows *= grow
        unfiltered *= selectivity[col] * math.prod(sizes[v] for v in new)
        bound.update(new)
        applied.add(col)
        steps.append(_Step(col, -1, filters()))
    for var in range(n_variables):
        if var not in bound:
            rows *= sizes[var]
            unfiltered *= sizes[var]
            cost += rows
            bound.add(var)
            steps.append(_Step(-1, var, filters()))
    if not steps:  # no variables: the one (empty) binding, filtered by ground literals
        steps.append(_Step(-1, -1, filters()))
    return cost, tuple(steps), unfiltered


def _groups(counts: NDArray[np.int64], chunk: int) -> Iterator[tuple[int, int]]:
    """Consecutive row ranges whose outputs add up to about ``chunk`` rows (at least one)."""
    ends = np.cumsum(counts)
    start, done = 0, 0
    while start < len(counts):
        stop = int(np.searchsorted(ends, done + chunk, side="right"))
        stop = max(stop, start + 1)
        yield start, stop
        done = int(ends[stop - 1])
        start = stop


def _keep(
    program: FormulaProgram,
    literals: list[AtomLiteral | EqualityLiteral],
    columns: tuple[int, ...],
    table: Columns,
    n: int,
    values: NDArray[np.int8],
) -> NDArray[np.bool_]:
    """Rows on which none of the literals ``columns`` is true (so the clause may not be)."""
    keep = np.ones(n, dtype=bool)
    for col in columns:
        lit = literals[col]
        if isinstance(lit, AtomLiteral):
            ids = np.full(n, lit.offset, dtype=np.int64)
            for stride, var, const in zip(lit.strides, lit.variables, lit.constants, strict=True):
                ids += stride * (table[var] if var >= 0 else const)
            keep &= values[ids] != (1 if lit.positive else 0)
        else:
            left = table[lit.left_variable] if lit.left_variable >= 0 else lit.left_constant
            right = table[lit.right_variable] if lit.right_variable >= 0 else lit.right_constant
            keep &= (np.asarray(left) == np.asarray(right)) != lit.positive
    return keep


def enumerate_clause(
    program: FormulaProgram,
    plan: ClausePlan,
    sets: AtomSets,
    values: NDArray[np.int8],
    chunk: int,
) -> Iterator[tuple[NDArray[np.int64], ...]]:
    """Candidate bindings of the planned clause, as chunks of one column per variable.

    A program without variables yields the empty tuple (its one binding) if it qualifies.
    """
    if plan.empty:
        return
    literals = [lit for c in program.clauses for lit in c]
    prepared: list[tuple[Columns, list[int], NDArray[np.int64], NDArray[np.int64]]] = []
    bound: list[int] = []
    for step in plan.steps:
        if step.column < 0:
            prepared.append(({}, [], np.zeros(0, np.int64), np.zeros(0, np.int64)))
            if step.variable >= 0:
                bound.append(step.variable)
            continue
        lit = literals[step.column]
        assert isinstance(lit, AtomLiteral)
        members = sets.members(lit)
        on = [v for v in members if v in bound]
        key = _ravel(members, on, program.variable_sizes)
        order = np.argsort(key, kind="stable")
        prepared.append((members, on, key[order], order))
        bound.extend(v for v in members if v not in bound)
    yield from _run(program, literals, plan.steps, prepared, 0, {}, 1, values, chunk)


def _ravel(table: Columns, on: list[int], sizes: tuple[int, ...]) -> NDArray[np.int64]:
    n = len(next(iter(table.values()))) if table else 0
    key = np.zeros(n, dtype=np.int64)
    for var in on:
        key = key * sizes[var] + table[var]
    return key


def _run(
    program: FormulaProgram,
    literals: list[AtomLiteral | EqualityLiteral],
    steps: tuple[_Step, ...],
    prepared: list[tuple[Columns, list[int], NDArray[np.int64], NDArray[np.int64]]],
    at: int,
    table: Columns,
    n: int,
    values: NDArray[np.int8],
    chunk: int,
) -> Iterator[tuple[NDArray[np.int64], ...]]:
    if at == len(steps):
        if n:
            yield tuple(table[v] for v in range(len(program.variables)))
        return
    step = steps[at]
    members, on, sorted_keys, order = prepared[at]
    if step.column >= 0:
        if on:
            key = _ravel(table, on, program.variable_sizes)
            low = np.searchsorted(sorted_keys, key, side="left")
            counts = np.searchsorted(sorted_keys, key, side="right") - low
        else:  # nothing bound yet in common: every row pairs with every member
            low = np.zeros(n, dtype=np.int64)
            counts = np.full(n, len(order), dtype=np.int64)
    elif step.variable >= 0:
        counts = np.full(n, program.variable_sizes[step.variable], dtype=np.int64)
    else:
        counts = np.ones(n, dtype=np.int64)
    for start, stop in _groups(counts, chunk):
        part = counts[start:stop]
        total = int(part.sum())
        if total == 0:
            continue
        row = np.repeat(np.arange(start, stop), part)
        within = np.arange(total) - np.repeat(np.cumsum(part) - part, part)
        grown = {v: column[row] for v, column in table.items()}
        if step.column >= 0:
            member = order[np.repeat(low[start:stop], part) + within]
            for v, column in members.items():
                if v not in grown:
                    grown[v] = column[member]
        elif step.variable >= 0:
            grown[step.variable] = within.astype(np.int64)
        keep = _keep(program, literals, step.filters, grown, total, values)
        if not keep.all():
            grown = {v: column[keep] for v, column in grown.items()}
            total = int(keep.sum())
        yield from _run(program, literals, steps, prepared, at + 1, grown, total, values, chunk)
