"""Gibbs sampling: each sweep resamples every variable from its conditional distribution.

A variable outside blocks is flipped with probability P(x') / (P(x) + P(x')), computed
from the change of the soft score; a flip that would make a hard factor false is never
taken. An exactly-one block is resampled as a whole: the true member is drawn from the
distribution over members (each evaluated by a swap).

Rao-Blackwellisation comes for free: the conditional log-odds each update computes (given
the others' current values, a state of the stationary chain) are what the driver averages,
so a sweep writes them out and no second pass over the variables is needed.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mlncla.inference.conditionals import block_log_odds, block_softmax
from mlncla.inference.state import (
    flip,
    move,
    next_uniform,
    set_violation,
)

__all__ = ["gibbs_sweep", "gibbs_sweeps"]


@njit(cache=True)
def _resample_block(b, S, D, out):  # type: ignore[no-untyped-def]
    start, stop = S.block_ptr[b], S.block_ptr[b + 1]
    m = stop - start
    scores = np.empty(m)
    hard = np.empty(m, dtype=np.int64)
    for k in range(m):
        v = S.block_variables[start + k]
        if D.world[v] == 0:
            move(v, S, D)
        scores[k] = D.score[0]
        hard[k] = D.counts[1]
    top, total = block_softmax(scores, hard)
    if len(out):
        block_log_odds(S, start, scores, hard, top, total, out)
    fewest = hard.min()
    u = next_uniform(D.rng) * total
    chosen = m - 1
    for k in range(m):
        if hard[k] == fewest:
            u -= np.exp(scores[k] - top)
            if u < 0.0:
                chosen = k
                break
    v = S.block_variables[start + chosen]
    if D.world[v] == 0:
        move(v, S, D)
    D.block_true[b] = v


@njit(cache=True)
def _flip_effect(v, S, D):  # type: ignore[no-untyped-def]
    """(change of the number of false hard factors, change of the soft score) if ``v``
    were flipped, read off the counts without changing them; (0, nan) when two of its
    occurrences share a factor (their effects do not add up: flip it to know)."""
    x, ntrue, nsat = D.world, D.true_literals, D.satisfied_clauses
    fcp, lpos, lcl, cfac = (
        S.factor_clause_ptr,
        S.literal_positive,
        S.literal_clause,
        S.clause_factor,
    )
    hard, weight, occurrence = S.factor_hard, S.factor_weight, S.occurrence_literal
    soft_delta = 0.0
    hard_delta = 0
    previous = -1
    for k in range(S.occurrence_ptr[v], S.occurrence_ptr[v + 1]):
        lit = occurrence[k]
        c = lcl[lit]
        f = cfac[c]
        if f == previous:  # occurrences are in literal order, so a factor's are adjacent
            return 0, np.nan
        previous = f
        satisfied = nsat[f]
        if (x[v] == 1) == (lpos[lit] == 1):
            if ntrue[c] == 1:
                satisfied -= 1
        elif ntrue[c] == 0:
            satisfied += 1
        n_clauses = fcp[f + 1] - fcp[f]
        before, after = nsat[f] == n_clauses, satisfied == n_clauses
        if before != after:
            if hard[f]:
                hard_delta += -1 if after else 1
            else:
                soft_delta += weight[f] if after else -weight[f]
    return hard_delta, soft_delta


@njit(cache=True, inline="always")
def _take_flip(v, S, D):  # type: ignore[no-untyped-def]
    """:func:`~mlncla.inference.state.flip`, inlined into the sweep: a call passing both
    state tuples costs several times the flip itself."""
    x, ntrue, nsat = D.world, D.true_literals, D.satisfied_clauses
    fcp, lpos, lcl, cfac = (
        S.factor_clause_ptr,
        S.literal_positive,
        S.literal_clause,
        S.clause_factor,
    )
    hard, weight, occurrence, requirement = (
        S.factor_hard,
        S.factor_weight,
        S.occurrence_literal,
        D.requirement,
    )
    x[v] = 1 - x[v]
    now_true = x[v] == 1
    soft_change = 0.0
    hard_change = 0
    for k in range(S.occurrence_ptr[v], S.occurrence_ptr[v + 1]):
        lit = occurrence[k]
        c = lcl[lit]
        f = cfac[c]
        n_clauses = fcp[f + 1] - fcp[f]
        before = nsat[f] == n_clauses
        if now_true == (lpos[lit] == 1):
            ntrue[c] += 1
            if ntrue[c] == 1:
                nsat[f] += 1
        else:
            ntrue[c] -= 1
            if ntrue[c] == 0:
                nsat[f] -= 1
        after = nsat[f] == n_clauses
        if before != after:
            if hard[f]:
                hard_change += -1 if after else 1
            else:
                soft_change += weight[f] if after else -weight[f]
            if requirement[f] != 0:
                set_violation(f, (requirement[f] == 1) != after, D)
    D.counts[1] += hard_change
    D.score[0] += soft_change


@njit(cache=True)
def gibbs_sweep(S, D, out):  # type: ignore[no-untyped-def]
    """Resample every variable (blocks as a whole) once, in index order; if ``out`` has
    entries, write each variable's conditional log-odds at its update into it.

    A variable's flip is evaluated from the counts (:func:`_flip_effect`) and applied
    only if taken: in a coupled network most flips are refused, and applying and undoing
    them cost ten times as much (a flip call passes both state tuples). The decisions and
    the random stream are those of flipping first and undoing (the pure-Python twin)."""
    n_var = len(D.world)
    vblk, bptr, bvar = S.variable_block, S.block_ptr, S.block_variables
    world, rng = D.world, D.rng
    for v in range(n_var):
        b = vblk[v]
        if b >= 0:
            if bvar[bptr[b]] == v:
                _resample_block(b, S, D, out)
            continue
        was_true = world[v] == 1
        hard_delta, delta = _flip_effect(v, S, D)
        if np.isnan(delta):
            score_before, hard_before = D.score[0], D.counts[1]
            flip(v, S, D)
            hard_delta, delta = D.counts[1] - hard_before, D.score[0] - score_before
            flip(v, S, D)
        if hard_delta != 0:
            # the flipped value breaks (or mends) a hard factor: stay (or take it)
            if len(out):
                out[v] = np.inf if (hard_delta > 0) == was_true else -np.inf
            if hard_delta < 0:
                _take_flip(v, S, D)
            continue
        if len(out):
            out[v] = -delta if was_true else delta
        if next_uniform(rng) < 1.0 / (1.0 + np.exp(-delta)):
            _take_flip(v, S, D)


@njit(cache=True)
def gibbs_sweeps(S, D, states, log_odds):  # type: ignore[no-untyped-def]
    """One sweep per row of ``states``; each row gets the world after it and, if
    ``log_odds`` has columns, every variable's conditional log-odds in it."""
    for row in range(len(states)):
        gibbs_sweep(S, D, log_odds[row] if log_odds.shape[1] else log_odds[0, :0])
        states[row, :] = D.world
    return 0
