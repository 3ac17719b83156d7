"""MC-SAT (Poon & Domingos 2006): slice sampling with satisfiability constraints.

Each iteration, given the current world x:
  * every hard factor must stay true;
  * a soft factor with w > 0 that is true in x must stay true with probability 1 - e^-w;
  * a soft factor with w < 0 that is false in x must stay false with probability 1 - e^w;
then the next world is drawn from the worlds satisfying these requirements. SampleSAT's
uniform draw is made here by a lazy random walk over that solution set (propose a flip, or
a swap inside an exactly-one block; reject it if a requirement breaks), which leaves the
uniform distribution invariant, so the chain targets the MLN's distribution exactly. (A
set of hard formulas whose solutions are not connected by single flips or swaps, such as a
hard ``A <=> B``, is not mixed across; such components are usually small enough for
exact inference, which ``method="auto"`` uses.)
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mlncla.inference.state import (
    CNT,
    FHARD,
    FW,
    REQ,
    RNG,
    X,
    factor_value,
    move,
    next_index,
    next_uniform,
    reset_requirements,
    undo,
)

__all__ = ["mcsat_iterations"]


@njit(cache=True)
def _select_requirements(S, D):  # type: ignore[no-untyped-def]
    fw, fhard, req = S[FW], S[FHARD], D[REQ]
    for f in range(len(fw)):
        if fhard[f]:
            req[f] = 1
            continue
        w = fw[f]
        value = factor_value(f, S, D)
        req[f] = 0
        if w > 0.0 and value:
            req[f] = 1 if next_uniform(D[RNG]) < -np.expm1(-w) else 0
        elif w < 0.0 and not value:
            req[f] = 2 if next_uniform(D[RNG]) < -np.expm1(w) else 0
    reset_requirements(S, D)


@njit(cache=True)
def mcsat_iterations(S, D, chain, first_row, walk_steps):  # type: ignore[no-untyped-def]
    """Run ``len(chain) - first_row`` iterations; row i of ``chain`` gets the i-th world.

    Rows before ``first_row`` are not written (the caller runs burn-in with a 0-row chain
    slice). Returns the number of iterations in which the requirements could not be kept.
    """
    n_var = len(D[X])
    failures = 0
    for row in range(first_row, len(chain)):
        _select_requirements(S, D)
        if D[CNT][0] != 0:
            failures += 1
        for _ in range(walk_steps):
            # A lazy walk (stay put half the time) is aperiodic: with one free variable a
            # plain walk would alternate deterministically.
            v = next_index(D[RNG], n_var)
            if next_uniform(D[RNG]) < 0.5:
                continue
            partner = move(v, S, D)
            if D[CNT][0] != 0:
                undo(v, partner, S, D)
        chain[row, :] = D[X]
    return failures
