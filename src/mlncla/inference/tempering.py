"""Parallel tempering (replica exchange) over the Gibbs and MC-SAT kernels.

Swendsen & Wang (1986), Geyer (1991); review: Earl & Deem (2005). K replicas of the
network run at inverse temperatures 1 = b_0 > b_1 > ... > b_{K-1}, replica k targeting

    P_b(x) ~ exp(b S(x))   on the worlds satisfying the hard factors      (S: soft score)

with the ordinary kernels (a Gibbs sweep, or an MC-SAT iteration) on weights b w. After
each round of one step per replica, adjacent levels (even pairs on even rounds, odd pairs
on odd rounds: the deterministic even-odd scheme, Okabe et al. 2001, Syed et al. 2021)
exchange their worlds with probability

    min(1, exp((b_k - b_{k+1}) (S(x_{k+1}) - S(x_k))))

(hard factors do not depend on b and cancel), which leaves the product of the P_b
invariant. The b_0 = 1 level is therefore a chain targeting P that receives the modes hot
replicas find by crossing barriers no single-site or slice move crosses at b = 1; its
kernel's conditional log-odds give Rao-Blackwellised marginals as in the plain samplers.
Only the soft score depends on b, so an exchange swaps the levels of two copies (their
weights) and never their worlds.

**Ladder.** The hottest level puts the heaviest soft coupling at
``SamplerOptions.hottest_coupling`` (default ``HOTTEST_COUPLING``: there chains mix; auto
tries a shorter ladder first, see :mod:`mlncla.inference.sampling`). The ladder starts
geometric with ``INITIAL_LEVELS`` levels; during burn-in it is re-placed ``ADAPTATIONS``
times (:func:`place_ladder`): with lambda(b) = sd(S) / sqrt(pi) measured at each level
and Lambda(b) its integral from b = 1 (the communication barrier of Syed et al. 2021,
sec. 3), the new levels sit at equal steps of Lambda, as many as bring the expected
acceptance of each pair to about ``TARGET_ACCEPTANCE`` (at most ``MAX_LEVELS``). After
burn-in the ladder is fixed, so the kept samples come from one time-homogeneous chain.

**Replicas as one network.** The K copies are disjoint copies of the network in one set
of kernel arrays (:func:`replicate`), so one compiled call sweeps them all (a call per
copy cost more in argument passing than a small sweep); a level change rewrites the
copy's weights.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mlncla.inference.algorithms import LocalSolution, Progress, SamplerOptions
from mlncla.inference.chains import ChainStatistics, batches, chain_seeds, per_chain_samples
from mlncla.inference.kernels import gibbs_sweeps, recount
from mlncla.inference.samplers import initial_state, mcsat_step
from mlncla.inference.sampling import HOTTEST_COUPLING
from mlncla.inference.state import (
    StaticArrays,
    WorldState,
    kernel_arrays,
    new_state,
    seed_state,
)
from mlncla.inference.subnetwork import LocalNetwork

__all__ = [
    "TemperingReport",
    "hottest_beta",
    "place_ladder",
    "replicate",
    "tempered_gibbs",
    "tempered_mcsat",
]

INITIAL_LEVELS = 12
MAX_LEVELS = 96
TARGET_ACCEPTANCE = 0.3
ADAPTATIONS = 2

Step = Callable[[StaticArrays, WorldState, NDArray[np.int8], NDArray[np.float64]], int]
StepFor = Callable[[LocalNetwork], Step]  # the kernel step for a (replicated) network


@dataclass(frozen=True, slots=True)
class TemperingReport:
    """The ladder after burn-in (over all chains: the most levels) and its swap rates
    while sampling (per adjacent pair, the mean over chains)."""

    levels: int
    betas: tuple[float, ...]
    swap_acceptance: tuple[float, ...]


def hottest_beta(local: LocalNetwork, coupling: float = HOTTEST_COUPLING) -> float:
    """The hottest inverse temperature: the heaviest soft coupling (a factor over several
    atoms) weighs ``coupling`` there (1 if none is heavier).

    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> local = SimpleNamespace(factor_weight=np.array([9.0, -3.0]),
    ...     factor_hard=np.array([False, False]), factor_clause_ptr=np.array([0, 1, 2]),
    ...     clause_literal_ptr=np.array([0, 2, 3]))
    >>> round(hottest_beta(local), 4), round(hottest_beta(local, coupling=2.0), 4)
    (0.0556, 0.2222)
    """
    literals = np.diff(local.clause_literal_ptr[local.factor_clause_ptr])
    couples = (literals > 1) & ~local.factor_hard
    heaviest = float(np.abs(local.factor_weight[couples]).max()) if couples.any() else 0.0
    return min(1.0, coupling / heaviest) if heaviest > 0 else 1.0


def place_ladder(betas: NDArray[np.float64], spread: NDArray[np.float64]) -> NDArray[np.float64]:
    """Levels at equal steps of the communication barrier Lambda(b) = int lambda db, with
    lambda = sd(S) / sqrt(pi) per level (half the mean |S(x) - S(x')| of two independent
    worlds if S is normal; Syed et al. 2021, sec. 3), as many as make each step's expected
    rejection about 1 - TARGET_ACCEPTANCE. ``betas`` decrease from 1; ``spread`` is the
    standard deviation of the soft score at each.

    >>> import numpy as np
    >>> place_ladder(np.array([1.0, 0.5, 0.25]), np.zeros(3)).tolist()
    [1.0, 0.25]
    >>> new = place_ladder(np.array([1.0, 0.5, 0.25]), np.array([10.0, 1.0, 1.0]))
    >>> len(new), bool(new[1] > 0.8)
    (4, True)
    """
    density = spread / np.sqrt(np.pi)
    steps = 0.5 * (density[1:] + density[:-1]) * -np.diff(betas)
    cumulative = np.concatenate(([0.0], np.cumsum(steps)))
    total = float(cumulative[-1])
    levels = int(np.clip(np.ceil(total / (1.0 - TARGET_ACCEPTANCE)) + 1, 2, MAX_LEVELS))
    placed = np.interp(np.linspace(0.0, total, levels), cumulative, -betas)
    new: NDArray[np.float64] = -placed
    new[0], new[-1] = 1.0, betas[-1]
    return new


def replicate(local: LocalNetwork, copies: int) -> LocalNetwork:
    """``copies`` disjoint copies of ``local`` as one network (copy k's variables are
    k n .. (k + 1) n - 1, its factors likewise), so that one kernel call steps them all."""
    n = local.n_variables
    k = np.arange(copies, dtype=np.int64)

    def tiled(array: NDArray[Any]) -> NDArray[Any]:
        return np.tile(array, copies)

    def offset(array: NDArray[np.int64], by: int) -> NDArray[np.int64]:
        return (array[None, :] + by * k[:, None]).reshape(-1)

    def ptr(pointers: NDArray[np.int64]) -> NDArray[np.int64]:
        counts = np.tile(np.diff(pointers), copies)
        return np.concatenate(([0], np.cumsum(counts))).astype(np.int64)

    return LocalNetwork(
        variables=tiled(local.variables),
        component=offset(local.component, local.n_components),
        n_components=local.n_components * copies,
        factors=tiled(local.factors),
        factor_component=offset(local.factor_component, local.n_components),
        factor_weight=tiled(local.factor_weight),
        factor_hard=tiled(local.factor_hard),
        factor_clause_ptr=ptr(local.factor_clause_ptr),
        clause_literal_ptr=ptr(local.clause_literal_ptr),
        literal_variable=offset(local.literal_variable, n),
        literal_positive=tiled(local.literal_positive),
        block_ptr=ptr(local.block_ptr),
        block_variables=offset(local.block_variables, n),
        block_component=offset(local.block_component, local.n_components),
    )


class _Replicas:
    """One chain's replicas: copy c of the network is at level ``level[c]``, the kernel
    arrays carry weights b_level w, and ``scores`` holds each copy's unscaled soft score."""

    def __init__(
        self,
        local: LocalNetwork,
        options: SamplerOptions,
        seed: NDArray[np.uint64],
        step_for: StepFor,
    ) -> None:
        self.local = local
        self.options = options
        self.step_for = step_for
        self.step = step_for(local)
        self.seed = int(seed[0])
        self.betas = np.ones(1)
        self.S, self.D = initial_state(local, options, seed)
        self.level = np.zeros(1, dtype=np.int64)
        self._index(1)

    def _index(self, copies: int) -> None:
        # the copies are equal blocks of factors, copy c's at rows c of a (copies, factors)
        # view: weights and scores by broadcasting, not by indexing every factor
        one = self.local
        self.n_clauses = np.diff(self.S.factor_clause_ptr).reshape(copies, one.n_factors)
        self.soft_weight = np.where(one.factor_hard, 0.0, one.factor_weight)  # b = 1
        self.weight = one.factor_weight.astype(np.float64)
        self.reset_counts()

    def reset_counts(self) -> None:
        pairs = max(len(self.betas) - 1, 0)
        self.tries = np.zeros(pairs)
        self.accepted = np.zeros(pairs)
        self.score_sum = np.zeros(len(self.betas))
        self.score_square = np.zeros(len(self.betas))
        self.rounds = 0

    def scores(self) -> NDArray[np.float64]:
        """Each copy's soft score at b = 1."""
        true = self.D.satisfied_clauses.reshape(self.n_clauses.shape) == self.n_clauses
        scores: NDArray[np.float64] = true.astype(np.float64) @ self.soft_weight
        return scores

    def set_weights(self, scores: NDArray[np.float64] | None = None) -> None:
        """Weights and the total score for the current levels (``scores``: the copies')."""
        np.multiply(
            self.weight[None, :],
            self.betas[self.level][:, None],
            out=self.S.factor_weight.reshape(self.n_clauses.shape),
        )
        scores = self.scores() if scores is None else scores
        self.D.score[0] = float(np.dot(self.betas[self.level], scores))

    def place(self, betas: NDArray[np.float64]) -> None:
        """Move to the levels ``betas``: each new copy starts from the world of the copy
        at the nearest old level."""
        n = self.local.n_variables
        at_level = np.argsort(self.level)
        old = self.betas
        worlds = [
            self.D.world[c * n : (c + 1) * n].copy()
            for c in at_level[np.abs(old[None, :] - betas[:, None]).argmin(axis=1)]
        ]
        self.betas = np.asarray(betas, dtype=np.float64)
        copies = len(betas)
        one = self.local
        many = replicate(one, copies) if copies > 1 else one
        self.step = self.step_for(many)
        self.S = kernel_arrays(many)
        rng = seed_state(int(np.random.SeedSequence([self.seed, copies]).generate_state(1)[0]))
        self.D = new_state(self.S, rng)
        self.D.world[:] = np.concatenate(worlds)
        self.D.requirement[:] = self.S.factor_hard.astype(np.int8)
        recount(self.S, self.D)
        self.level = np.arange(copies, dtype=np.int64)
        self._index(copies)
        self.set_weights()

    def exchange(self, parity: int, rng: np.random.Generator) -> None:
        """Offer the exchanges of the pairs (k, k + 1), k = parity, parity + 2, ..."""
        b = self.betas
        scores = self.scores()
        at_level = np.argsort(self.level)
        level_score = scores[at_level]
        self.score_sum += level_score
        self.score_square += level_score * level_score
        self.rounds += 1
        changed = False
        for k in range(parity, len(b) - 1, 2):
            cold, hot = at_level[k], at_level[k + 1]
            log_alpha = (b[k] - b[k + 1]) * (scores[hot] - scores[cold])
            self.tries[k] += 1
            if log_alpha >= 0 or rng.random() < np.exp(log_alpha):
                self.accepted[k] += 1
                self.level[cold], self.level[hot] = k + 1, k
                changed = True
        if changed:
            self.set_weights(scores)

    def spread(self) -> NDArray[np.float64]:
        rounds = max(self.rounds, 1)
        mean = self.score_sum / rounds
        return np.sqrt(np.maximum(self.score_square / rounds - mean * mean, 0.0))

    def cold(self) -> slice:
        """The variables of the copy at b = 1."""
        c = int(np.flatnonzero(self.level == 0)[0])
        n = self.local.n_variables
        return slice(c * n, (c + 1) * n)


def _rounds(
    replicas: _Replicas,
    count: int,
    rng: np.random.Generator,
    tick: Callable[[int], None],
    kept: tuple[ChainStatistics, int] | None = None,
) -> int:
    """``count`` rounds (a step of every copy, then the exchanges); with ``kept``
    (statistics, chain), the b = 1 copy's conditionals go to the statistics, in batches
    (adding them costs more than a small sweep). Returns the steps' failures."""
    failed = 0
    step = replicas.step
    size = replicas.S.variable_block.size
    n = replicas.local.n_variables
    single = len(replicas.betas) == 1  # nothing to exchange: whole batches per call
    for start, stop in batches(count):
        rows = stop - start
        log_odds = np.zeros((rows, size if kept else 0))
        if single:
            states = np.zeros((rows, size), dtype=np.int8)
            failed += step(replicas.S, replicas.D, states, log_odds)
        else:
            states = np.zeros((1, size), dtype=np.int8)
            for row in range(rows):
                failed += step(replicas.S, replicas.D, states, log_odds[row : row + 1])
                if kept:  # the copy at b = 1 when it was swept (before the exchange)
                    log_odds[row, :n] = log_odds[row, replicas.cold()]
                replicas.exchange((start + row) % 2, rng)
        if kept:
            kept[0].add(kept[1], start, log_odds[:, :n])
        tick(rows)
    return failed


def _run(
    local: LocalNetwork, options: SamplerOptions, progress: Progress, step_for: StepFor
) -> LocalSolution:
    n_var = local.n_variables
    per_chain = per_chain_samples(options.samples, options.chains)
    statistics = ChainStatistics(options.chains, per_chain, n_var)
    hottest = hottest_beta(local, options.hottest_coupling or HOTTEST_COUPLING)
    # adaptation needs a few exchanges per pair between re-placements
    burn_in = max(options.burn_in, 16 * (ADAPTATIONS + 1))
    adapt_at = {burn_in * (a + 1) // (ADAPTATIONS + 1) for a in range(ADAPTATIONS)}
    total = options.chains * (burn_in + per_chain)
    failures = 0
    done = [0]

    def tick(rows: int) -> None:
        done[0] += rows
        if progress is not None:
            progress(done[0], total)

    chains: list[_Replicas] = []
    for c, seed in enumerate(chain_seeds(options.seed, options.chains)):
        replicas = _Replicas(local, options, seed, step_for)
        if hottest < 1.0:
            replicas.place(hottest ** np.linspace(0.0, 1.0, INITIAL_LEVELS))
        exchange_rng = np.random.default_rng(np.random.SeedSequence([replicas.seed, 1]))

        phases = sorted(adapt_at) if len(replicas.betas) > 1 else []
        previous = 0
        for end in phases:
            failures += _rounds(replicas, end - previous, exchange_rng, tick)
            replicas.place(place_ladder(replicas.betas, replicas.spread()))
            replicas.reset_counts()
            previous = end
        failures += _rounds(replicas, burn_in - previous, exchange_rng, tick)
        replicas.reset_counts()  # the ladder is fixed from here: count the kept rounds only
        kept = (statistics, c)
        failures += _rounds(replicas, per_chain, exchange_rng, tick, kept)
        chains.append(replicas)
    longest = max(chains, key=lambda chain: len(chain.betas))
    swaps = [chain.accepted / np.maximum(chain.tries, 1) for chain in chains]
    width = min(len(s) for s in swaps)
    rates = np.mean([s[:width] for s in swaps], axis=0)
    last = chains[-1]
    cold = last.cold()
    return LocalSolution(
        marginals=statistics.mean(),
        log_odds=statistics.log_odds(),
        state=last.D.world[cold].copy(),
        effective_samples=statistics.effective_samples(),
        unsatisfied_hard=int(last.D.counts[1]),
        rhat=statistics.rhat(),
        failures=failures,
        tempering=TemperingReport(
            levels=len(longest.betas),
            betas=tuple(float(b) for b in longest.betas),
            swap_acceptance=tuple(float(a) for a in rates),
        ),
    )


def tempered_gibbs(
    local: LocalNetwork, options: SamplerOptions, progress: Progress = None
) -> LocalSolution:
    """Parallel tempering over Gibbs sweeps (see the module text)."""
    return _run(local, options, progress, lambda _network: gibbs_sweeps)


def tempered_mcsat(
    local: LocalNetwork, options: SamplerOptions, progress: Progress = None
) -> LocalSolution:
    """Parallel tempering over MC-SAT iterations (hard factors stay hard at every level)."""
    # SampleSAT's visits and excursion limit follow the size of the replicated network
    return _run(local, options, progress, lambda network: mcsat_step(network, options))
