"""Incremental truth bookkeeping shared by the sampling and MAP kernels (numba).

The kernels take two tuples of arrays. ``S`` (static, from :func:`kernel_arrays`) is the
structure of a local network: CSR factor -> clause -> literal, variable -> literal
occurrences, exactly-one blocks. ``D`` (dynamic, from :func:`new_state`) is a world and
what depends on it: per clause its number of true literals, per factor its number of
satisfied clauses, the soft score, the count of false hard factors, and an indexable set of
factors violating their *requirement* (0 none, 1 must be true, 2 must be false), so that
WalkSAT picks one in O(1). A flip costs O(occurrences of the flipped variable).

Variables in an exactly-one block only move by *swaps* (the true member hands over to
another), so every state the kernels visit satisfies every block.

Random numbers come from SplitMix64 (one uint64 of state), so the compiled kernels and
their pure-Python twins (:mod:`mlncla.inference.reference`) draw the same stream.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from mlncla.inference._numba_cache import configure_numba_cache
from mlncla.inference.subnetwork import LocalNetwork

# Every kernel module imports this one first: numba picks the cache place of a
# ``@njit(cache=True)`` function when it is decorated, so it must be settled before.
configure_numba_cache()

from numba import njit  # noqa: E402

__all__ = ["kernel_arrays", "new_state", "seed_state"]

# Static tuple S
FCP, CLP, LVAR, LPOS, LCL, CFAC, OPTR, OLIT, FW, FHARD, VBLK, BPTR, BVAR = range(13)
# Dynamic tuple D
X, NTRUE, NSAT, REQ, ULIST, UPOS, CNT, SCORE, BTRUE, RNG, VCOST, COST = range(12)

GOLDEN = np.uint64(0x9E3779B97F4A7C15)
MIX1 = np.uint64(0xBF58476D1CE4E5B9)
MIX2 = np.uint64(0x94D049BB133111EB)


def seed_state(seed: int | None) -> NDArray[np.uint64]:
    """The one-word SplitMix64 state for ``seed`` (fresh entropy when ``None``)."""
    return np.random.SeedSequence(seed).generate_state(1, dtype=np.uint64)


def kernel_arrays(local: LocalNetwork) -> tuple[NDArray[Any], ...]:
    """The static tuple ``S`` for ``local``."""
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
    return (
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


def new_state(S: tuple[NDArray[Any], ...], rng: NDArray[np.uint64]) -> tuple[NDArray[Any], ...]:
    """A dynamic tuple ``D`` (all false; call :func:`random_world` to initialise)."""
    n_var = len(S[VBLK])
    n_fac = len(S[FW])
    n_clause = len(S[CFAC])
    return (
        np.zeros(n_var, dtype=np.int8),
        np.zeros(n_clause, dtype=np.int32),
        np.zeros(n_fac, dtype=np.int32),
        np.zeros(n_fac, dtype=np.int8),
        np.zeros(n_fac, dtype=np.int64),
        np.full(n_fac, -1, dtype=np.int64),
        np.zeros(2, dtype=np.int64),
        np.zeros(1, dtype=np.float64),
        np.zeros(len(S[BPTR]) - 1, dtype=np.int64),
        rng,
        np.ones(n_fac, dtype=np.float64),
        np.zeros(1, dtype=np.float64),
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
def _set_violation(f, violated, D):  # type: ignore[no-untyped-def]
    unsat_list, unsat_pos, counters = D[ULIST], D[UPOS], D[CNT]
    if violated and unsat_pos[f] < 0:
        unsat_pos[f] = counters[0]
        unsat_list[counters[0]] = f
        counters[0] += 1
        D[COST][0] += D[VCOST][f]
    elif not violated and unsat_pos[f] >= 0:
        D[COST][0] -= D[VCOST][f]
        last = unsat_list[counters[0] - 1]
        slot = unsat_pos[f]
        unsat_list[slot] = last
        unsat_pos[last] = slot
        unsat_pos[f] = -1
        counters[0] -= 1


@njit(cache=True)
def factor_value(f, S, D):  # type: ignore[no-untyped-def]
    return D[NSAT][f] == S[FCP][f + 1] - S[FCP][f]


@njit(cache=True)
def flip(v, S, D):  # type: ignore[no-untyped-def]
    """Flip variable ``v`` and update every count that depends on it."""
    x, ntrue, nsat = D[X], D[NTRUE], D[NSAT]
    fcp, lpos, lcl, cfac = S[FCP], S[LPOS], S[LCL], S[CFAC]
    x[v] = 1 - x[v]
    for k in range(S[OPTR][v], S[OPTR][v + 1]):
        lit = S[OLIT][k]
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
            if S[FHARD][f]:
                D[CNT][1] += -1 if after else 1
            else:
                D[SCORE][0] += S[FW][f] if after else -S[FW][f]
            r = D[REQ][f]
            if r != 0:
                _set_violation(f, (r == 1) != after, D)


@njit(cache=True)
def move(v, S, D):  # type: ignore[no-untyped-def]
    """Flip ``v`` (a swap inside its block); returns the partner flipped too, or -1.

    Returns -2 (and changes nothing) for the only member of a block.
    """
    b = S[VBLK][v]
    if b < 0:
        flip(v, S, D)
        return -1
    start, stop = S[BPTR][b], S[BPTR][b + 1]
    if D[X][v] == 0:
        partner = D[BTRUE][b]
    else:
        m = stop - start
        if m < 2:
            return -2
        partner = S[BVAR][start + next_index(D[RNG], m - 1)]
        if partner == v:
            partner = S[BVAR][stop - 1]
    flip(v, S, D)
    flip(partner, S, D)
    D[BTRUE][b] = v if D[X][v] == 1 else partner
    return partner


@njit(cache=True)
def undo(v, partner, S, D):  # type: ignore[no-untyped-def]
    if partner == -2:
        return
    flip(v, S, D)
    if partner >= 0:
        flip(partner, S, D)
        D[BTRUE][S[VBLK][v]] = v if D[X][v] == 1 else partner


@njit(cache=True)
def recount(S, D):  # type: ignore[no-untyped-def]
    """Recompute every count from ``x`` and the requirement set from ``required``."""
    x, counters = D[X], D[CNT]
    fcp, clp, lvar, lpos = S[FCP], S[CLP], S[LVAR], S[LPOS]
    counters[0] = 0
    counters[1] = 0
    D[SCORE][0] = 0.0
    D[COST][0] = 0.0
    for f in range(len(S[FW])):
        D[UPOS][f] = -1
        sat = 0
        for c in range(fcp[f], fcp[f + 1]):
            t = 0
            for lit in range(clp[c], clp[c + 1]):
                if (x[lvar[lit]] == 1) == (lpos[lit] == 1):
                    t += 1
            D[NTRUE][c] = t
            if t > 0:
                sat += 1
        D[NSAT][f] = sat
        value = sat == fcp[f + 1] - fcp[f]
        if S[FHARD][f]:
            if not value:
                counters[1] += 1
        elif value:
            D[SCORE][0] += S[FW][f]
        r = D[REQ][f]
        if r != 0 and (r == 1) != value:
            _set_violation(f, True, D)
    bptr, bvar = S[BPTR], S[BVAR]
    for b in range(len(bptr) - 1):
        for k in range(bptr[b], bptr[b + 1]):
            if x[bvar[k]] == 1:
                D[BTRUE][b] = bvar[k]


@njit(cache=True)
def reset_requirements(S, D):  # type: ignore[no-untyped-def]
    """Rebuild the violation set after ``D[REQ]`` changed (counts stay valid)."""
    D[CNT][0] = 0
    D[COST][0] = 0.0
    for f in range(len(S[FW])):
        D[UPOS][f] = -1
    for f in range(len(S[FW])):
        r = D[REQ][f]
        if r != 0 and (r == 1) != factor_value(f, S, D):
            _set_violation(f, True, D)


@njit(cache=True)
def random_world(S, D):  # type: ignore[no-untyped-def]
    """Uniform random values; each block gets one uniformly chosen true member."""
    x = D[X]
    for v in range(len(x)):
        x[v] = 1 if next_uniform(D[RNG]) < 0.5 else 0
    bptr, bvar = S[BPTR], S[BVAR]
    for b in range(len(bptr) - 1):
        for k in range(bptr[b], bptr[b + 1]):
            x[bvar[k]] = 0
        chosen = bvar[bptr[b] + next_index(D[RNG], bptr[b + 1] - bptr[b])]
        x[chosen] = 1
    recount(S, D)
