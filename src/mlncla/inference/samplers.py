"""The sampler drivers: chains, burn-in and diagnostics around the numba kernels.

They call the kernels through :mod:`mlncla.inference.kernels` (compiled, or their Python
versions while the compiled code is being built after an install).

Imported only when a component is sampled (see :mod:`mlncla.inference.algorithms`), so
that exact inference -- every component of the affordance MLN -- never loads numba.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mlncla.errors import HardConstraintError
from mlncla.inference.algorithms import LocalSolution, Progress, SamplerOptions
from mlncla.inference.chains import ChainStatistics, batches, chain_seeds, per_chain_samples
from mlncla.inference.kernels import (
    gibbs_sweeps,
    maxwalksat,
    mcsat_iterations,
    note_progress,
    random_world,
    recount,
    reset_requirements,
    walksat,
)
from mlncla.inference.mcsat import default_temperature
from mlncla.inference.state import kernel_arrays, new_state, seed_state
from mlncla.inference.subnetwork import LocalNetwork

__all__ = ["MAX_DEFAULT_VISITS", "gibbs", "initial_state", "maxwalksat_map", "mcsat", "mcsat_step"]

MAX_DEFAULT_VISITS = 100


def initial_state(local: LocalNetwork, options: SamplerOptions, rng):  # type: ignore[no-untyped-def]
    """Kernel arrays and a world satisfying the hard factors (WalkSAT from a random one)."""
    S = kernel_arrays(local)
    D = new_state(S, rng)
    random_world(S, D)
    D.requirement[:] = local.factor_hard.astype(np.int8)
    reset_requirements(S, D)
    max_flips = options.max_flips or max(100_000, 100 * local.n_variables)
    if not walksat(S, D, max_flips, options.noise):
        raise HardConstraintError(
            f"no world satisfying the hard formulas was found ({int(D.counts[0])} hard "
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
        D.world[:] = best
    D.violation_cost[:] = 1.0
    D.requirement[:] = local.factor_hard.astype(np.int8)
    recount(S, D)


def _run_chains(
    local: LocalNetwork,
    options: SamplerOptions,
    progress: Progress,
    step: Callable[..., int],
) -> LocalSolution:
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
    note_progress(done, total)
    failures = 0
    proposed = accepted = 0
    D = None
    for c, rng in enumerate(chain_seeds(options.seed, options.chains)):
        S, D = initial_state(local, options, rng)
        for start, stop in batches(options.burn_in):
            failures += step(S, D, states[: stop - start], no_log_odds[: stop - start])
            done += stop - start
            note_progress(done, total)
            if progress is not None:
                progress(done, total)
        for start, stop in batches(per_chain):
            rows = stop - start
            failures += step(S, D, states[:rows], log_odds[:rows])
            statistics.add(c, start, log_odds[:rows])
            if chain is not None:
                chain[c * per_chain + start : c * per_chain + stop] = states[:rows]
            done += rows
            note_progress(done, total)
            if progress is not None:
                progress(done, total)
        proposed += int(D.moves[0])
        accepted += int(D.moves[1])
    assert D is not None
    return LocalSolution(
        marginals=statistics.mean(),
        log_odds=statistics.log_odds(),
        state=D.world.copy(),
        effective_samples=statistics.effective_samples(),
        unsatisfied_hard=int(D.counts[1]),
        chain=chain,
        rhat=statistics.rhat(),
        failures=failures,
        moves=(proposed, accepted),
    )


def mcsat_step(local: LocalNetwork, options: SamplerOptions) -> Callable[..., int]:
    """The MC-SAT step ``(S, D, states, log_odds) -> failures`` with the options' settings."""
    # Any number of visits to SAT(M) leaves its uniform distribution invariant; more mix
    # the slice better but cost O(visits) moves per iteration. Past about 100 the Gibbs
    # sweep that closes each iteration does the rest: at 1000 people, 100 visits give the
    # same error as 1394 (0.0010 vs 0.0011 against the reference) in a fifth of the time.
    visits = (
        options.walk_steps
        if options.walk_steps is not None
        else min(local.n_variables + 10, MAX_DEFAULT_VISITS)
    )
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

    return step


def mcsat(local: LocalNetwork, options: SamplerOptions, progress: Progress = None) -> LocalSolution:
    """MC-SAT chains; see :func:`mlncla.inference.algorithms.run_mcsat`."""
    return _run_chains(local, options, progress, mcsat_step(local, options))


def gibbs(local: LocalNetwork, options: SamplerOptions, progress: Progress = None) -> LocalSolution:
    """Gibbs sampling (:mod:`mlncla.inference.gibbs`); as :func:`mcsat` otherwise."""
    return _run_chains(local, options, progress, gibbs_sweeps)


def maxwalksat_map(
    local: LocalNetwork, options: SamplerOptions, progress: Progress = None
) -> LocalSolution:
    """The most probable world of the local components, by MaxWalkSAT.

    Parameters
    ----------
    local : LocalNetwork
        The components to solve.
    options : SamplerOptions
        ``tries``, ``max_flips`` (0: at least 100,000 or 100 per variable), ``noise``, ``seed``.
    progress : Progress
        Unused; accepted for the signature common to the solvers.

    Returns
    -------
    LocalSolution
        The best state found, also as 0/1 marginals, with infinite effective sample sizes.

    Raises
    ------
    HardConstraintError
        If no state satisfying every hard ground formula was found.
    """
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
