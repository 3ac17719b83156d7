"""Pure-Python twins of the MC-SAT and Gibbs kernels, for tests.

They make the same random draws in the same order as the compiled kernels, but keep no
incremental counts: every factor's truth is recomputed from the world when needed. Given a
seed, twin and kernel must produce identical chains. Only networks without hard factors
are supported (the kernels' initial WalkSAT then draws nothing).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mlncla.inference.state import seed_state
from mlncla.inference.subnetwork import LocalNetwork

__all__ = ["SplitMix64", "gibbs_twin", "mcsat_twin"]

_MASK = (1 << 64) - 1


class SplitMix64:
    def __init__(self, seed: int | None) -> None:
        self.state = int(seed_state(seed)[0])

    def uniform(self) -> float:
        self.state = (self.state + 0x9E3779B97F4A7C15) & _MASK
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
        z = z ^ (z >> 31)
        return (z >> 11) * (1.0 / 9007199254740992.0)

    def index(self, n: int) -> int:
        return min(int(self.uniform() * n), n - 1)


class _World:
    def __init__(self, local: LocalNetwork, rng: SplitMix64) -> None:
        if local.factor_hard.any():
            raise ValueError("the twins support networks without hard factors only")
        self.local = local
        self.rng = rng
        self.x = [0] * local.n_variables
        self.block_of = [-1] * local.n_variables
        self.blocks = [
            [int(v) for v in local.block_variables[local.block_ptr[b] : local.block_ptr[b + 1]]]
            for b in range(local.n_blocks)
        ]
        for b, members in enumerate(self.blocks):
            for v in members:
                self.block_of[v] = b

    def value(self, f: int) -> bool:
        local = self.local
        for c in range(local.factor_clause_ptr[f], local.factor_clause_ptr[f + 1]):
            lits = range(local.clause_literal_ptr[c], local.clause_literal_ptr[c + 1])
            if not any(
                (self.x[local.literal_variable[i]] == 1) == bool(local.literal_positive[i])
                for i in lits
            ):
                return False
        return True

    def score(self) -> float:
        return sum(
            float(self.local.factor_weight[f]) for f in range(self.local.n_factors) if self.value(f)
        )

    def randomise(self) -> None:
        for v in range(len(self.x)):
            self.x[v] = 1 if self.rng.uniform() < 0.5 else 0
        for members in self.blocks:
            for v in members:
                self.x[v] = 0
            self.x[members[self.rng.index(len(members))]] = 1

    def true_member(self, b: int) -> int:
        return next(v for v in self.blocks[b] if self.x[v] == 1)

    def move(self, v: int) -> int:
        b = self.block_of[v]
        if b < 0:
            self.x[v] ^= 1
            return -1
        members = self.blocks[b]
        if self.x[v] == 0:
            partner = self.true_member(b)
        else:
            if len(members) < 2:
                return -2
            partner = members[self.rng.index(len(members) - 1)]
            if partner == v:
                partner = members[-1]
        self.x[v] ^= 1
        self.x[partner] ^= 1
        return partner

    def undo(self, v: int, partner: int) -> None:
        if partner == -2:
            return
        self.x[v] ^= 1
        if partner >= 0:
            self.x[partner] ^= 1


def mcsat_twin(
    local: LocalNetwork, *, samples: int, burn_in: int, seed: int | None, walk_steps: int
) -> NDArray[np.int8]:
    """The (samples x variables) chain of MC-SAT, naively."""
    world = _World(local, SplitMix64(seed))
    world.randomise()
    rows = []
    n_var = local.n_variables
    for iteration in range(burn_in + samples):
        required: list[tuple[int, bool]] = []
        for f in range(local.n_factors):
            w = float(local.factor_weight[f])
            value = world.value(f)
            if w > 0 and value:
                if world.rng.uniform() < -math.expm1(-w):
                    required.append((f, True))
            elif w < 0 and not value and world.rng.uniform() < -math.expm1(w):
                required.append((f, False))
        for _ in range(walk_steps):
            v = world.rng.index(n_var)
            if world.rng.uniform() < 0.5:
                continue
            partner = world.move(v)
            if any(world.value(f) != want for f, want in required):
                world.undo(v, partner)
        if iteration >= burn_in:
            rows.append(list(world.x))
    return np.array(rows, dtype=np.int8).reshape(samples, n_var)


def gibbs_twin(
    local: LocalNetwork, *, samples: int, burn_in: int, seed: int | None
) -> NDArray[np.int8]:
    """The (samples x variables) chain of Gibbs sampling, naively."""
    world = _World(local, SplitMix64(seed))
    world.randomise()
    rows = []
    for iteration in range(burn_in + samples):
        for v in range(local.n_variables):
            b = world.block_of[v]
            if b >= 0:
                if world.blocks[b][0] == v:
                    scores = []
                    for u in world.blocks[b]:
                        if world.x[u] == 0:
                            world.move(u)
                        scores.append(world.score())
                    top = max(scores)
                    total = sum(math.exp(s - top) for s in scores)
                    draw = world.rng.uniform() * total
                    chosen = len(scores) - 1
                    for k, s in enumerate(scores):
                        draw -= math.exp(s - top)
                        if draw < 0:
                            chosen = k
                            break
                    u = world.blocks[b][chosen]
                    if world.x[u] == 0:
                        world.move(u)
                continue
            before = world.score()
            world.x[v] ^= 1
            delta = world.score() - before
            if world.rng.uniform() >= 1.0 / (1.0 + math.exp(-delta)):
                world.x[v] ^= 1
        if iteration >= burn_in:
            rows.append(list(world.x))
    return np.array(rows, dtype=np.int8).reshape(samples, local.n_variables)
