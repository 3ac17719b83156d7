"""The registry of approximate algorithms run on components too large to enumerate.

Each is a function ``(local, options, progress) -> LocalSolution``; register your own with
``ALGORITHMS.register(name, function)``. The built-in ones import their drivers and numba
kernels (:mod:`mlncla.inference.samplers`) on first use.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from mlncla.inference.chains import effective_sample_size
from mlncla.inference.subnetwork import LocalNetwork
from mlncla.options import Integer, Real, validate
from mlncla.registry import Registry

if TYPE_CHECKING:
    from mlncla.inference.tempering import TemperingReport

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
    walk_steps: int | None = None  # SampleSAT visits per MC-SAT step; default min(n + 10, 100)
    p_walk: float = 0.5  # SampleSAT: probability of a WalkSAT proposal (Alchemy's 50 %)
    temperature: float | None = None  # SampleSAT temperature; default mcsat.default_temperature
    max_excursion: int | None = None  # SampleSAT moves away from SAT(M) before undoing
    gibbs_sweep: bool = True  # MC-SAT: end each iteration with a Gibbs sweep (see mcsat)
    noise: float = 0.5  # WalkSAT random-walk probability
    max_flips: int | None = None  # WalkSAT / MaxWalkSAT flips per try
    tries: int = 3  # MaxWalkSAT restarts
    # tempering: the weight of the heaviest soft coupling at the hottest level
    # (default sampling.HOTTEST_COUPLING)
    hottest_coupling: float | None = None

    def __post_init__(self) -> None:
        validate(
            self,
            samples=Integer(low=1),
            burn_in=Integer(low=0),
            seed=Integer(optional=True),
            chains=Integer(low=1),
            walk_steps=Integer(low=1, optional=True),
            # simulated-annealing moves are needed for the walk to stay exact
            p_walk=Real(low=0.0, high=1.0, open_high=True),
            temperature=Real(low=0.0, open_low=True, optional=True),
            max_excursion=Integer(low=1, optional=True),
            noise=Real(low=0.0, high=1.0),
            max_flips=Integer(low=1, optional=True),
            tries=Integer(low=1),
            hottest_coupling=Real(low=0.0, open_low=True, optional=True),
        )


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
    moves: tuple[int, int] = (0, 0)  # SampleSAT moves proposed, accepted (all chains)
    log_odds: NDArray[np.float64] | None = None  # of the marginals, accurate near 0 and 1
    tempering: TemperingReport | None = None  # the ladder and swap rates, if tempered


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
    from mlncla.inference.samplers import mcsat

    return mcsat(local, options, progress)


def run_gibbs(
    local: LocalNetwork, options: SamplerOptions, progress: Progress = None
) -> LocalSolution:
    """Gibbs sampling (:mod:`mlncla.inference.gibbs`); as :func:`run_mcsat` otherwise."""
    from mlncla.inference.samplers import gibbs

    return gibbs(local, options, progress)


def run_maxwalksat(
    local: LocalNetwork, options: SamplerOptions, progress: Progress = None
) -> LocalSolution:
    """The MAP state by MaxWalkSAT (:mod:`mlncla.inference.walksat`)."""
    from mlncla.inference.samplers import maxwalksat_map

    return maxwalksat_map(local, options, progress)


def run_tempering(
    local: LocalNetwork, options: SamplerOptions, progress: Progress = None
) -> LocalSolution:
    """Parallel tempering (:mod:`mlncla.inference.tempering`): over Gibbs sweeps, or over
    MC-SAT iterations when ``local`` has hard factors (which tempered Gibbs cannot cross).
    """
    from mlncla.inference.tempering import tempered_gibbs, tempered_mcsat

    solver = tempered_mcsat if local.factor_hard.any() else tempered_gibbs
    return solver(local, options, progress)


ALGORITHMS: Registry[Callable[[LocalNetwork, SamplerOptions, Progress], LocalSolution]]
ALGORITHMS = Registry("inference algorithm")
ALGORITHMS.register("mcsat", run_mcsat)
ALGORITHMS.register("gibbs", run_gibbs)
ALGORITHMS.register("maxwalksat", run_maxwalksat)
ALGORITHMS.register("tempering", run_tempering)
