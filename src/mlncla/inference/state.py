"""Incremental truth bookkeeping shared by the sampling and MAP kernels (numba).

The kernels take two named tuples of arrays (numba compiles attribute access on them).
``S`` (:class:`StaticArrays`, from :func:`kernel_arrays`) is the structure of a local
network: CSR factor -> clause -> literal, variable -> literal occurrences, exactly-one
blocks. ``D`` (:class:`WorldState`, from :func:`new_state`) is a world and what depends
on it: per clause its number of true literals, per factor its number of
satisfied clauses, the soft score, the count of false hard factors, and an indexable set of
factors violating their *requirement* (0 none, 1 must be true, 2 must be false), so that
WalkSAT picks one in O(1). A flip costs O(occurrences of the flipped variable).

Variables in an exactly-one block only move by *swaps* (the true member hands over to
another), so every state the kernels visit satisfies every block.

Random numbers come from SplitMix64 (one uint64 of state), so the compiled kernels and
their pure-Python twins (:mod:`mlncla.inference.reference`) draw the same stream.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from mlncla.inference._numba_cache import configure_numba_cache
from mlncla.inference.subnetwork import LocalNetwork

# Every kernel module imports this one first: numba picks the cache place of a
# ``@njit(cache=True)`` function when it is decorated, so it must be settled before.
configure_numba_cache()

from numba import njit  # noqa: E402

__all__ = ["StaticArrays", "WorldState", "kernel_arrays", "new_state", "seed_state"]


class StaticArrays(NamedTuple):
    """The structure of a local network, as the kernels read it (never written)."""

    factor_clause_ptr: NDArray[np.int64]  # CSR factor -> clauses
    clause_literal_ptr: NDArray[np.int64]  # CSR clause -> literals
    literal_variable: NDArray[np.int64]
    literal_positive: NDArray[np.int8]
    literal_clause: NDArray[np.int64]
    clause_factor: NDArray[np.int64]
    occurrence_ptr: NDArray[np.int64]  # CSR variable -> its literals (occurrence_literal)
    occurrence_literal: NDArray[np.int64]
    factor_weight: NDArray[np.float64]
    factor_hard: NDArray[np.bool_]
    variable_block: NDArray[np.int64]  # -1 outside exactly-one blocks
    block_ptr: NDArray[np.int64]  # CSR block -> block_variables
    block_variables: NDArray[np.int64]


class WorldState(NamedTuple):
    """A world and what the kernels keep up to date with it."""

    world: NDArray[np.int8]  # truth value per variable
    true_literals: NDArray[np.int32]  # per clause
    satisfied_clauses: NDArray[np.int32]  # per factor
    requirement: NDArray[np.int8]  # per factor: 0 none, 1 must be true, 2 must be false
    unmet_list: NDArray[np.int64]  # the factors whose requirement is not met, packed ...
    unmet_position: NDArray[np.int64]  # ... and each factor's place in it (-1: met)
    counts: NDArray[np.int64]  # [unmet requirements, false hard factors]
    score: NDArray[np.float64]  # [soft score]
    block_true: NDArray[np.int64]  # the true member of each block
    rng: NDArray[np.uint64]  # SplitMix64 state
    violation_cost: NDArray[np.float64]  # per factor, for MaxWalkSAT
    cost: NDArray[np.float64]  # [total violation cost]
    moves: NDArray[np.int64]  # SampleSAT [moves proposed, moves accepted] (diagnostics)


GOLDEN = np.uint64(0x9E3779B97F4A7C15)
MIX1 = np.uint64(0xBF58476D1CE4E5B9)
MIX2 = np.uint64(0x94D049BB133111EB)


def seed_state(seed: int | None) -> NDArray[np.uint64]:
    """The one-word SplitMix64 state for ``seed`` (fresh entropy when ``None``)."""
    state = np.random.SeedSequence(seed).generate_state(1, dtype=np.uint64)
    return state.astype(np.uint64, copy=False)


def kernel_arrays(local: LocalNetwork) -> StaticArrays:
    """The static arrays ``S`` for ``local``."""
    n_var = local.n_variables
    clause_factor = np.repeat(
        np.arange(local.n_factors, dtype=np.int64), np.diff(local.factor_clause_ptr)
    )
    literal_clause = np.repeat(
        np.arange(len(clause_factor), dtype=np.int64), np.diff(local.clause_literal_ptr)
    )
    order = np.argsort(local.literal_variable, kind="stable").astype(np.int64)
    counts = np.bincount(local.literal_variable, minlength=n_var)
    variable_block = np.full(n_var, -1, dtype=np.int64)
    variable_block[local.block_variables] = np.repeat(
        np.arange(local.n_blocks, dtype=np.int64), np.diff(local.block_ptr)
    )
    return StaticArrays(
        local.factor_clause_ptr.astype(np.int64),
        local.clause_literal_ptr.astype(np.int64),
        local.literal_variable.astype(np.int64),
        local.literal_positive.astype(np.int8),
        literal_clause,
        clause_factor,
        np.concatenate(([0], np.cumsum(counts))).astype(np.int64),
        order,
        local.factor_weight.astype(np.float64),
        local.factor_hard.astype(np.bool_),
        variable_block,
        local.block_ptr.astype(np.int64),
        local.block_variables.astype(np.int64),
    )


def new_state(S: StaticArrays, rng: NDArray[np.uint64]) -> WorldState:
    """A world state ``D`` (all false; call :func:`random_world` to initialise)."""
    n_var = len(S.variable_block)
    n_fac = len(S.factor_weight)
    n_clause = len(S.clause_factor)
    return WorldState(
        np.zeros(n_var, dtype=np.int8),
        np.zeros(n_clause, dtype=np.int32),
        np.zeros(n_fac, dtype=np.int32),
        np.zeros(n_fac, dtype=np.int8),
        np.zeros(n_fac, dtype=np.int64),
        np.full(n_fac, -1, dtype=np.int64),
        np.zeros(2, dtype=np.int64),
        np.zeros(1, dtype=np.float64),
        np.zeros(len(S.block_ptr) - 1, dtype=np.int64),
        rng,
        np.ones(n_fac, dtype=np.float64),
        np.zeros(1, dtype=np.float64),
        np.zeros(2, dtype=np.int64),
    )


@njit(cache=True)
def next_uniform(rng):  # type: ignore[no-untyped-def]
    """SplitMix64 step -> a float in [0, 1) with 53 random bits."""
    rng[0] = rng[0] + GOLDEN
    z = rng[0]
    z = (z ^ (z >> np.uint64(30))) * MIX1
    z = (z ^ (z >> np.uint64(27))) * MIX2
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def next_index(rng, n):  # type: ignore[no-untyped-def]
    return min(int(next_uniform(rng) * n), n - 1)


@njit(cache=True)
def set_violation(f, violated, D):  # type: ignore[no-untyped-def]
    unsat_list, unsat_pos, counters = D.unmet_list, D.unmet_position, D.counts
    if violated and unsat_pos[f] < 0:
        unsat_pos[f] = counters[0]
        unsat_list[counters[0]] = f
        counters[0] += 1
        D.cost[0] += D.violation_cost[f]
    elif not violated and unsat_pos[f] >= 0:
        D.cost[0] -= D.violation_cost[f]
        last = unsat_list[counters[0] - 1]
        slot = unsat_pos[f]
        unsat_list[slot] = last
        unsat_pos[last] = slot
        unsat_pos[f] = -1
        counters[0] -= 1


@njit(cache=True)
def factor_value(f, S, D):  # type: ignore[no-untyped-def]
    return D.satisfied_clauses[f] == S.factor_clause_ptr[f + 1] - S.factor_clause_ptr[f]


@njit(cache=True)
def flip(v, S, D):  # type: ignore[no-untyped-def]
    """Flip variable ``v`` and update every count that depends on it."""
    x, ntrue, nsat = D.world, D.true_literals, D.satisfied_clauses
    fcp, lpos, lcl, cfac = (
        S.factor_clause_ptr,
        S.literal_positive,
        S.literal_clause,
        S.clause_factor,
    )
    x[v] = 1 - x[v]
    for k in range(S.occurrence_ptr[v], S.occurrence_ptr[v + 1]):
        lit = S.occurrence_literal[k]
        c = lcl[lit]
        f = cfac[c]
        n_clauses = fcp[f + 1] - fcp[f]
        before = nsat[f] == n_clauses
        if (x[v] == 1) == (lpos[lit] == 1):
            ntrue[c] += 1
            if ntrue[c] == 1:
                nsat[f] += 1
        else:
            ntrue[c] -= 1
            if ntrue[c] == 0:
                nsat[f] -= 1
        after = nsat[f] == n_clauses
        if before != after:
            if S.factor_hard[f]:
                D.counts[1] += -1 if after else 1
            else:
                D.score[0] += S.factor_weight[f] if after else -S.factor_weight[f]
            r = D.requirement[f]
            if r != 0:
                set_violation(f, (r == 1) != after, D)


@njit(cache=True)
def move(v, S, D):  # type: ignore[no-untyped-def]
    """Flip ``v`` (a swap inside its block); returns the partner flipped too, or -1.

    Returns -2 (and changes nothing) for the only member of a block.
    """
    b = S.variable_block[v]
    if b < 0:
        flip(v, S, D)
        return -1
    start, stop = S.block_ptr[b], S.block_ptr[b + 1]
    if D.world[v] == 0:
        partner = D.block_true[b]
    else:
        m = stop - start
        if m < 2:
            return -2
        partner = S.block_variables[start + next_index(D.rng, m - 1)]
        if partner == v:
            partner = S.block_variables[stop - 1]
    flip(v, S, D)
    flip(partner, S, D)
    D.block_true[b] = v if D.world[v] == 1 else partner
    return partner


@njit(cache=True)
def undo(v, partner, S, D):  # type: ignore[no-untyped-def]
    if partner == -2:
        return
    flip(v, S, D)
    if partner >= 0:
        flip(partner, S, D)
        D.block_true[S.variable_block[v]] = v if D.world[v] == 1 else partner


@njit(cache=True)
def recount(S, D):  # type: ignore[no-untyped-def]
    """Recompute every count from ``x`` and the requirement set from ``required``."""
    x, counters = D.world, D.counts
    fcp, clp, lvar, lpos = (
        S.factor_clause_ptr,
        S.clause_literal_ptr,
        S.literal_variable,
        S.literal_positive,
    )
    counters[0] = 0
    counters[1] = 0
    D.score[0] = 0.0
    D.cost[0] = 0.0
    for f in range(len(S.factor_weight)):
        D.unmet_position[f] = -1
        sat = 0
        for c in range(fcp[f], fcp[f + 1]):
            t = 0
            for lit in range(clp[c], clp[c + 1]):
                if (x[lvar[lit]] == 1) == (lpos[lit] == 1):
                    t += 1
            D.true_literals[c] = t
            if t > 0:
                sat += 1
        D.satisfied_clauses[f] = sat
        value = sat == fcp[f + 1] - fcp[f]
        if S.factor_hard[f]:
            if not value:
                counters[1] += 1
        elif value:
            D.score[0] += S.factor_weight[f]
        r = D.requirement[f]
        if r != 0 and (r == 1) != value:
            set_violation(f, True, D)
    bptr, bvar = S.block_ptr, S.block_variables
    for b in range(len(bptr) - 1):
        for k in range(bptr[b], bptr[b + 1]):
            if x[bvar[k]] == 1:
                D.block_true[b] = bvar[k]


@njit(cache=True)
def reset_requirements(S, D):  # type: ignore[no-untyped-def]
    """Rebuild the violation set after ``D.requirement`` changed (counts stay valid)."""
    D.counts[0] = 0
    D.cost[0] = 0.0
    for f in range(len(S.factor_weight)):
        D.unmet_position[f] = -1
    for f in range(len(S.factor_weight)):
        r = D.requirement[f]
        if r != 0 and (r == 1) != factor_value(f, S, D):
            set_violation(f, True, D)


@njit(cache=True)
def random_world(S, D):  # type: ignore[no-untyped-def]
    """Uniform random values; each block gets one uniformly chosen true member."""
    x = D.world
    for v in range(len(x)):
        x[v] = 1 if next_uniform(D.rng) < 0.5 else 0
    bptr, bvar = S.block_ptr, S.block_variables
    for b in range(len(bptr) - 1):
        for k in range(bptr[b], bptr[b + 1]):
            x[bvar[k]] = 0
        chosen = bvar[bptr[b] + next_index(D.rng, bptr[b + 1] - bptr[b])]
        x[chosen] = 1
    recount(S, D)
