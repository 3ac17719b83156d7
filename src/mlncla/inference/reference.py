"""Pure-Python twins of the MC-SAT (SampleSAT) and Gibbs kernels, for tests.

They make the same random draws in the same order as the compiled kernels, but keep no
incremental counts: a factor's truth, the soft score and the hard count are recomputed
from the world whenever needed. The one piece of order-dependent bookkeeping the kernels'
random choices depend on -- the list of broken constraints WalkSAT draws from, appended to
and removed from by swapping in the last entry -- is mirrored event for event. Given the
same initial world and random state, twin and kernel produce identical chains (and
conditional log-odds equal to rounding).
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
    """The SplitMix64 generator in pure Python, drawing the same numbers as the compiled kernels.

    Parameters
    ----------
    seed : int or None
        Seed, turned into a state as for the kernels (fresh entropy if None).
    state : int or None
        The 64-bit state to start from, instead of a seed.
    """

    def __init__(self, seed: int | None = None, *, state: int | None = None) -> None:
        self.state = int(seed_state(seed)[0]) if state is None else int(state)

    def uniform(self) -> float:
        """The next draw, uniform in [0, 1) with 53 bits of precision."""
        self.state = (self.state + 0x9E3779B97F4A7C15) & _MASK
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
        z = z ^ (z >> 31)
        return (z >> 11) * (1.0 / 9007199254740992.0)

    def index(self, n: int) -> int:
        """The next draw as an integer uniform in ``0 .. n - 1``."""
        return min(int(self.uniform() * n), n - 1)


class _World:
    def __init__(self, local: LocalNetwork, x: NDArray[np.int8], rng: SplitMix64) -> None:
        self.local = local
        self.rng = rng
        self.x = [int(v) for v in x]
        self.moves = [0, 0]  # SampleSAT moves proposed, accepted
        self.block_of = [-1] * local.n_variables
        self.blocks = [
            [int(v) for v in local.block_variables[local.block_ptr[b] : local.block_ptr[b + 1]]]
            for b in range(local.n_blocks)
        ]
        for b, members in enumerate(self.blocks):
            for v in members:
                self.block_of[v] = b
        fcp, clp = local.factor_clause_ptr, local.clause_literal_ptr
        self.clauses = [list(range(fcp[f], fcp[f + 1])) for f in range(local.n_factors)]
        self.literals = [list(range(clp[c], clp[c + 1])) for c in range(len(clp) - 1)]
        self.clause_factor = [f for f in range(local.n_factors) for _ in self.clauses[f]]
        self.literal_clause = [c for c in range(len(clp) - 1) for _ in self.literals[c]]
        self.occurrences: list[list[int]] = [[] for _ in range(local.n_variables)]
        for lit, v in enumerate(local.literal_variable):
            self.occurrences[int(v)].append(lit)
        self.required = [0] * local.n_factors
        self.broken: list[int] = []

    # truth, recomputed
    def literal_true(self, lit: int, x: list[int] | None = None) -> bool:
        x = self.x if x is None else x
        v = int(self.local.literal_variable[lit])
        return (x[v] == 1) == bool(self.local.literal_positive[lit])

    def n_true(self, c: int) -> int:
        return sum(self.literal_true(lit) for lit in self.literals[c])

    def value(self, f: int) -> bool:
        return all(self.n_true(c) > 0 for c in self.clauses[f])

    def score(self) -> float:
        w = self.local.factor_weight
        hard = self.local.factor_hard
        return sum(
            float(w[f]) for f in range(self.local.n_factors) if not hard[f] and self.value(f)
        )

    def hard_false(self) -> int:
        hard = self.local.factor_hard
        return sum(1 for f in range(self.local.n_factors) if hard[f] and not self.value(f))

    def violates(self, f: int) -> bool:
        r = self.required[f]
        return r != 0 and (r == 1) != self.value(f)

    # the broken list, as the kernel keeps it
    def _set_violation(self, f: int, violated: bool) -> None:
        if violated and f not in self.broken:
            self.broken.append(f)
        elif not violated and f in self.broken:
            slot = self.broken.index(f)
            last = self.broken.pop()
            if last != f:
                self.broken[slot] = last

    def reset_broken(self) -> None:
        self.broken = [f for f in range(self.local.n_factors) if self.violates(f)]

    def flip(self, v: int) -> None:
        # Replays the kernel's per-literal events: a factor whose truth changes while the
        # literals of v are processed one by one enters or leaves the broken list then.
        old = list(self.x)
        new = list(self.x)
        new[v] = 1 - new[v]
        done: set[int] = set()
        for lit in self.occurrences[v]:
            c = self.literal_clause[lit]
            f = self.clause_factor[c]

            def factor_value(processed: set[int], f: int = f) -> bool:
                return all(
                    any(
                        self.literal_true(k, new if k in processed else old)
                        for k in self.literals[cc]
                    )
                    for cc in self.clauses[f]
                )

            before = factor_value(done)
            done.add(lit)
            after = factor_value(done)
            if before != after and self.required[f] != 0:
                self._set_violation(f, (self.required[f] == 1) != after)
        self.x = new

    def true_member(self, b: int) -> int:
        return next(v for v in self.blocks[b] if self.x[v] == 1)

    def move(self, v: int) -> int:
        b = self.block_of[v]
        if b < 0:
            self.flip(v)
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
        self.flip(v)
        self.flip(partner)
        return partner

    def undo(self, v: int, partner: int) -> None:
        if partner == -2:
            return
        self.flip(v)
        if partner >= 0:
            self.flip(partner)

    def randomise(self) -> None:
        for v in range(len(self.x)):
            self.x[v] = 1 if self.rng.uniform() < 0.5 else 0
        for members in self.blocks:
            for v in members:
                self.x[v] = 0
            self.x[members[self.rng.index(len(members))]] = 1

    # conditionals, naively
    def log_odds(self) -> list[float]:
        out = [0.0] * len(self.x)
        for v in range(len(self.x)):
            b = self.block_of[v]
            if b >= 0:
                if self.blocks[b][0] == v:
                    self._block_log_odds(b, out)
                continue
            values = []
            for value in (1, 0):
                saved = self.x[v]
                self.x[v] = value
                values.append((self.hard_false(), self.score()))
                self.x[v] = saved
            (h1, s1), (h0, s0) = values
            out[v] = (math.inf if h1 < h0 else -math.inf) if h1 != h0 else s1 - s0
        return out

    def _block_log_odds(self, b: int, out: list[float]) -> None:
        saved = list(self.x)
        options = []
        for u in self.blocks[b]:
            for m in self.blocks[b]:
                self.x[m] = 1 if m == u else 0
            options.append((self.hard_false(), self.score()))
        self.x = saved
        fewest = min(h for h, _ in options)
        top = max(s for h, s in options if h == fewest)
        weights = [math.exp(s - top) if h == fewest else 0.0 for h, s in options]
        total = sum(weights)
        for u, mine in zip(self.blocks[b], weights, strict=True):
            rest = total - mine
            if mine == 0.0:
                out[u] = -math.inf
            else:
                out[u] = math.inf if rest <= 0.0 else math.log(mine) - math.log(rest)

    # Gibbs
    def gibbs_sweep(self) -> list[float]:
        """One sweep; returns each variable's conditional log-odds at its update."""
        out = [0.0] * len(self.x)
        for v in range(len(self.x)):
            b = self.block_of[v]
            if b >= 0:
                if self.blocks[b][0] == v:
                    self._block_log_odds(b, out)
                    self._resample_block(b)
                continue
            was_true = self.x[v] == 1
            score_before, hard_before = self.score(), self.hard_false()
            self.flip(v)
            hard_after = self.hard_false()
            if hard_after != hard_before:
                one_better = (hard_after > hard_before) == was_true
                out[v] = math.inf if one_better else -math.inf
                if hard_after > hard_before:
                    self.flip(v)
                continue
            delta = self.score() - score_before
            out[v] = -delta if was_true else delta
            if self.rng.uniform() >= 1.0 / (1.0 + math.exp(-delta)):
                self.flip(v)
        return out

    def _resample_block(self, b: int) -> None:
        options = []
        for u in self.blocks[b]:
            if self.x[u] == 0:
                self.move(u)
            options.append((self.hard_false(), self.score()))
        fewest = min(h for h, _ in options)
        top = max(s for h, s in options if h == fewest)
        total = sum(math.exp(s - top) for h, s in options if h == fewest)
        draw = self.rng.uniform() * total
        chosen = len(options) - 1
        for k, (h, s) in enumerate(options):
            if h == fewest:
                draw -= math.exp(s - top)
                if draw < 0:
                    chosen = k
                    break
        u = self.blocks[b][chosen]
        if self.x[u] == 0:
            self.move(u)

    # MC-SAT
    def select_requirements(self) -> None:
        local = self.local
        for f in range(local.n_factors):
            if local.factor_hard[f]:
                self.required[f] = 1
                continue
            w = float(local.factor_weight[f])
            value = self.value(f)
            self.required[f] = 0
            if w > 0 and value:
                self.required[f] = 1 if self.rng.uniform() < -math.expm1(-w) else 0
            elif w < 0 and not value:
                self.required[f] = 2 if self.rng.uniform() < -math.expm1(w) else 0
        self.reset_broken()

    def walk_probability(self, v: int) -> float:
        if not self.broken:
            return 0.0
        total = 0.0
        for lit in self.occurrences[v]:
            c = self.literal_clause[lit]
            f = self.clause_factor[c]
            if f not in self.broken:
                continue
            n_clauses = len(self.clauses[f])
            if self.required[f] == 1:
                if self.n_true(c) != 0:
                    continue
                n_false = sum(1 for cc in self.clauses[f] if self.n_true(cc) == 0)
                total += 1.0 / (n_false * len(self.literals[c]))
            elif self.literal_true(lit):
                total += 1.0 / (n_clauses * self.n_true(c))
        return total / len(self.broken)

    def walk_proposal(self) -> int:
        f = self.broken[self.rng.index(len(self.broken))]
        lvar = self.local.literal_variable
        if self.required[f] == 1:
            false = [c for c in self.clauses[f] if self.n_true(c) == 0]
            c = false[self.rng.index(len(false))]
            return int(lvar[self.literals[c][self.rng.index(len(self.literals[c]))]])
        c = self.clauses[f][self.rng.index(len(self.clauses[f]))]
        true = [lit for lit in self.literals[c] if self.literal_true(lit)]
        return int(lvar[true[self.rng.index(len(true))]])

    def samplesat(self, visits: int, p_walk: float, temperature: float, cap: int) -> int:
        n_var = len(self.x)
        seen = outside = failed = 0
        trail: list[tuple[int, int]] = []
        while seen < visits:
            broken = len(self.broken)
            a_before = p_walk if broken > 0 else 0.0
            if self.rng.uniform() < a_before:
                v = self.walk_proposal()
                if self.block_of[v] >= 0:
                    v = -1
            else:
                v = self.rng.index(n_var)
            u = self.rng.uniform()
            if v >= 0:
                in_block = self.block_of[v] >= 0
                q_forward = 0.0
                if not in_block:
                    q_forward = a_before * self.walk_probability(v) + (1.0 - a_before) / n_var
                partner = self.move(v)
                if partner != -2:
                    self.moves[0] += 1
                    after = len(self.broken)
                    a_after = p_walk if after > 0 else 0.0
                    if in_block:
                        ratio = (1.0 - a_after) / (1.0 - a_before)
                    else:
                        q_reverse = a_after * self.walk_probability(v) + (1.0 - a_after) / n_var
                        ratio = q_reverse / q_forward
                    accept = u < ratio * math.exp(-(after - broken) / temperature)
                    self.moves[1] += accept
                    if not accept:
                        self.undo(v, partner)
                    elif self.broken:
                        trail.append((v, partner))
            if not self.broken:
                seen += 1
                trail = []
                outside = 0
            else:
                outside += 1
                if outside >= cap:
                    for v, partner in reversed(trail):
                        self.undo(v, partner)
                    trail = []
                    outside = 0
                    failed = 1
                    seen += 1
        return failed


def mcsat_twin(
    local: LocalNetwork,
    x: NDArray[np.int8],
    rng_state: int,
    *,
    iterations: int,
    visits: int,
    p_walk: float,
    temperature: float,
    max_excursion: int,
    gibbs: bool,
) -> tuple[NDArray[np.int8], NDArray[np.float64], int, tuple[int, int]]:
    """MC-SAT from world ``x``: the (iterations x variables) worlds, log-odds, failures,
    and SampleSAT's (moves proposed, moves accepted)."""
    world = _World(local, x, SplitMix64(state=rng_state))
    states, log_odds = [], []
    failures = 0
    for _ in range(iterations):
        world.select_requirements()
        broken = 1 if world.broken else 0
        failed = world.samplesat(visits, p_walk, temperature, max_excursion)
        failures += max(broken, failed)
        conditionals = world.gibbs_sweep() if gibbs else world.log_odds()
        states.append(list(world.x))
        log_odds.append(conditionals)
    shape = (iterations, local.n_variables)
    return (
        np.array(states, dtype=np.int8).reshape(shape),
        np.array(log_odds, dtype=np.float64).reshape(shape),
        failures,
        (world.moves[0], world.moves[1]),
    )


def gibbs_twin(
    local: LocalNetwork, x: NDArray[np.int8], rng_state: int, *, iterations: int
) -> tuple[NDArray[np.int8], NDArray[np.float64]]:
    """Gibbs sweeps from world ``x``: the (iterations x variables) worlds and log-odds."""
    world = _World(local, x, SplitMix64(state=rng_state))
    states, log_odds = [], []
    for _ in range(iterations):
        conditionals = world.gibbs_sweep()
        states.append(list(world.x))
        log_odds.append(conditionals)
    shape = (iterations, local.n_variables)
    return (
        np.array(states, dtype=np.int8).reshape(shape),
        np.array(log_odds, dtype=np.float64).reshape(shape),
    )
