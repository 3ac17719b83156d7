"""The registry of approximate algorithms run on components too large to enumerate.

Each is a function ``(local, options, progress) -> LocalSolution``; register your own with
``ALGORITHMS.register(name, function)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mlncla.errors import HardConstraintError, InferenceError
from mlncla.inference.chains import (
    ChainStatistics,
    batches,
    chain_seeds,
    effective_sample_size,
    per_chain_samples,
)
from mlncla.inference.gibbs import gibbs_sweeps
from mlncla.inference.mcsat import default_temperature, mcsat_iterations
from mlncla.inference.state import (
    CNT,
    REQ,
    VCOST,
    X,
    kernel_arrays,
    new_state,
    random_world,
    recount,
    reset_requirements,
    seed_state,
)
from mlncla.inference.subnetwork import LocalNetwork
from mlncla.inference.walksat import maxwalksat, walksat
from mlncla.registry import Registry

__all__ = [
    "ALGORITHMS",
    "LocalSolution",
    "SamplerOptions",
    "effective_sample_size",
]

Progress = Callable[[int, int], None] | None


@dataclass(frozen=True, kw_only=True)
class SamplerOptions:
    """Options of the approximate algorithms (the engine builds them from its own).

    Raises
    ------
    InferenceError
        ``samples`` or ``chains`` below 1, negative ``burn_in``, ``p_walk`` outside
        [0, 1), or a non-positive ``temperature``.

    Examples
    --------
    >>> SamplerOptions(samples=500, chains=2).p_walk
    0.5
    """

    samples: int = 1000  # kept samples, in total over the chains
    burn_in: int = 100  # per chain
    seed: int | None = None
    chains: int = 1  # independent chains, seeds derived from ``seed``
    keep_chain: bool = True  # keep every sampled world (learning needs them)
    start_map: bool = False  # start each chain from a short MaxWalkSAT run (else random)
    walk_steps: int | None = None  # SampleSAT visits per MC-SAT step; default variables + 10
    p_walk: float = 0.5  # SampleSAT: probability of a WalkSAT proposal (Alchemy's 50 %)
    temperature: float | None = None  # SampleSAT temperature; default mcsat.default_temperature
    max_excursion: int | None = None  # SampleSAT moves away from SAT(M) before undoing
    gibbs_sweep: bool = True  # MC-SAT: end each iteration with a Gibbs sweep (see mcsat)
    noise: float = 0.5  # WalkSAT random-walk probability
    max_flips: int | None = None  # WalkSAT / MaxWalkSAT flips per try
    tries: int = 3  # MaxWalkSAT restarts

    def __post_init__(self) -> None:
        if self.samples < 1 or self.burn_in < 0 or self.chains < 1:
            raise InferenceError(
                f"samples and chains must be >= 1 and burn_in >= 0 (got samples="
                f"{self.samples}, burn_in={self.burn_in}, chains={self.chains})"
            )
        if not 0.0 <= self.p_walk < 1.0:
            raise InferenceError(
                f"p_walk must be in [0, 1), got {self.p_walk}",
                hint="simulated-annealing moves are needed for the walk to stay exact",
            )
        if self.temperature is not None and not self.temperature > 0:
            raise InferenceError(f"temperature must be > 0, got {self.temperature}")


@dataclass(frozen=True, eq=False)
class LocalSolution:
    """What an algorithm returns for a local network (per local variable)."""

    marginals: NDArray[np.float64]
    state: NDArray[np.int8]
    effective_samples: NDArray[np.float64]
    unsatisfied_hard: int
    chain: NDArray[np.int8] | None = None  # (samples x variables), if ``keep_chain``
    rhat: NDArray[np.float64] | None = None  # split-R-hat, from the samplers
    failures: int = 0  # MC-SAT steps whose constraints could not all be kept
    log_odds: NDArray[np.float64] | None = None  # of the marginals, accurate near 0 and 1


def _initial_state(local: LocalNetwork, options: SamplerOptions, rng):  # type: ignore[no-untyped-def]
    S = kernel_arrays(local)
    D = new_state(S, rng)
    random_world(S, D)
    D[REQ][:] = local.factor_hard.astype(np.int8)
    reset_requirements(S, D)
    max_flips = options.max_flips or max(100_000, 100 * local.n_variables)
    if not walksat(S, D, max_flips, options.noise):
        raise HardConstraintError(
            f"no world satisfying the hard formulas was found ({int(D[CNT][0])} hard "
            f"groundings still false after {max_flips:,} WalkSAT flips)",
            hint="check that the hard formulas and the evidence are consistent",
        )
    if options.start_map:
        _map_start(S, D, local, options)
    return S, D


def _map_start(S, D, local: LocalNetwork, options: SamplerOptions) -> None:  # type: ignore[no-untyped-def]
    # A chain started at random freezes, on strongly coupled models, into whichever
    # domains its first steps form and may never leave them (a cluster of friends all
    # smoking, in a model where smoking costs); starting near a mode of the whole
    # distribution puts it where the mass is. Each chain's own MaxWalkSAT run (own seed)
    # may end in a different mode, which split-R-hat then reports.
    best = np.zeros(local.n_variables, dtype=np.int8)
    flips = 10_000 + 20 * local.n_variables
    if maxwalksat(S, D, 1, flips, options.noise, best) == 0:
        D[X][:] = best
    D[VCOST][:] = 1.0
    D[REQ][:] = local.factor_hard.astype(np.int8)
    recount(S, D)


def _run_chains(local, options, progress, step):  # type: ignore[no-untyped-def]
    """Run ``options.chains`` chains of ``step(S, D, states, log_odds) -> failures``."""
    n_var = local.n_variables
    per_chain = per_chain_samples(options.samples, options.chains)
    statistics = ChainStatistics(options.chains, per_chain, n_var)
    chain = (
        np.zeros((options.chains * per_chain, n_var), dtype=np.int8) if options.keep_chain else None
    )
    states = np.zeros((64, n_var), dtype=np.int8)
    log_odds = np.zeros((64, n_var))
    no_log_odds = np.zeros((64, 0))
    total = options.chains * (options.burn_in + per_chain)
    done = 0
    failures = 0
    D = None
    for c, rng in enumerate(chain_seeds(options.seed, options.chains)):
        S, D = _initial_state(local, options, rng)
        for start, stop in batches(options.burn_in):
            failures += step(S, D, states[: stop - start], no_log_odds[: stop - start])
            done += stop - start
            if progress is not None:
                progress(done, total)
        for start, stop in batches(per_chain):
            rows = stop - start
            failures += step(S, D, states[:rows], log_odds[:rows])
            statistics.add(c, start, log_odds[:rows])
            if chain is not None:
                chain[c * per_chain + start : c * per_chain + stop] = states[:rows]
            done += rows
            if progress is not None:
                progress(done, total)
    assert D is not None
    return LocalSolution(
        marginals=statistics.mean(),
        log_odds=statistics.log_odds(),
        state=D[X].copy(),
        effective_samples=statistics.effective_samples(),
        unsatisfied_hard=int(D[CNT][1]),
        chain=chain,
        rhat=statistics.rhat(),
        failures=failures,
    )


def run_mcsat(
    local: LocalNetwork, options: SamplerOptions, progress: Progress = None
) -> LocalSolution:
    """MC-SAT with the Metropolis-corrected SampleSAT step (:mod:`mlncla.inference.mcsat`).

    Parameters
    ----------
    local
        The components to sample, as one local network.
    options
        Samples, burn-in, chains, seed and the SampleSAT settings.
    progress
        Called as ``progress(done, total)`` in iterations over all chains.

    Returns
    -------
    LocalSolution
        Rao-Blackwellised marginals and their log-odds, batch-means n_eff, split-R-hat,
        the last world, and the worlds themselves if ``options.keep_chain``.

    Raises
    ------
    HardConstraintError
        If WalkSAT finds no world satisfying the hard formulas to start from.
    """
    visits = options.walk_steps if options.walk_steps is not None else local.n_variables + 10
    temperature = options.temperature or default_temperature(local.n_variables)
    max_excursion = options.max_excursion or 100 * local.n_variables + 1000

    def step(S, D, states, log_odds):  # type: ignore[no-untyped-def]
        return mcsat_iterations(
            S,
            D,
            states,
            log_odds,
            visits,
            options.p_walk,
            temperature,
            max_excursion,
            options.gibbs_sweep,
        )

    return _run_chains(local, options, progress, step)


def run_gibbs(
    local: LocalNetwork, options: SamplerOptions, progress: Progress = None
) -> LocalSolution:
    """Gibbs sampling (:mod:`mlncla.inference.gibbs`); as :func:`run_mcsat` otherwise."""
    return _run_chains(local, options, progress, gibbs_sweeps)


def run_maxwalksat(
    local: LocalNetwork, options: SamplerOptions, progress: Progress = None
) -> LocalSolution:
    S = kernel_arrays(local)
    D = new_state(S, seed_state(options.seed))
    best = np.zeros(local.n_variables, dtype=np.int8)
    max_flips = options.max_flips or max(100_000, 100 * local.n_variables)
    hard = maxwalksat(S, D, options.tries, max_flips, options.noise, best)
    if hard > 0:
        raise HardConstraintError(
            f"MaxWalkSAT found no state satisfying the hard formulas ({hard} hard groundings "
            f"false after {options.tries} tries of {max_flips:,} flips)",
            hint="check the hard formulas against the evidence, or raise max_flips",
        )
    return LocalSolution(
        marginals=best.astype(np.float64),
        state=best,
        effective_samples=np.full(local.n_variables, np.inf),
        unsatisfied_hard=int(hard),
    )


ALGORITHMS: Registry[Callable[[LocalNetwork, SamplerOptions, Progress], LocalSolution]]
ALGORITHMS = Registry("inference algorithm")
ALGORITHMS.register("mcsat", run_mcsat)
ALGORITHMS.register("gibbs", run_gibbs)
ALGORITHMS.register("maxwalksat", run_maxwalksat)
