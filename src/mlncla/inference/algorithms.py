"""The registry of approximate algorithms run on components too large to enumerate.

Each is a function ``(local, options, progress) -> LocalSolution``; register your own with
``ALGORITHMS.register(name, function)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mlncla.errors import HardConstraintError
from mlncla.inference.gibbs import gibbs_sweeps
from mlncla.inference.mcsat import mcsat_iterations
from mlncla.inference.state import (
    CNT,
    REQ,
    X,
    kernel_arrays,
    new_state,
    random_world,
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
    samples: int = 1000
    burn_in: int = 100
    seed: int | None = None
    walk_steps: int | None = None  # MC-SAT moves per sample; default 2 x variables + 10
    noise: float = 0.5  # WalkSAT random-walk probability
    max_flips: int | None = None  # WalkSAT / MaxWalkSAT flips per try
    tries: int = 3  # MaxWalkSAT restarts


@dataclass(frozen=True, eq=False)
class LocalSolution:
    marginals: NDArray[np.float64]
    state: NDArray[np.int8]
    effective_samples: NDArray[np.float64]
    unsatisfied_hard: int
    chain: NDArray[np.int8] | None = None  # (samples x variables), from the samplers


def effective_sample_size(chain: NDArray[np.int8]) -> NDArray[np.float64]:
    """Per column of a (samples x variables) chain: Geyer's initial positive sequence.

    n_eff = n / (1 + 2 sum_k rho_k), with autocorrelations summed in adjacent pairs while
    the pair sums stay positive. A constant column has n_eff = n.
    """
    n, m = chain.shape
    out = np.full(m, float(n))
    if n < 4:
        return out
    x = chain.astype(np.float64) - chain.mean(axis=0)
    variance = (x * x).mean(axis=0)
    live = variance > 0
    if not live.any():
        return out
    size = 1 << int(np.ceil(np.log2(2 * n)))
    spectrum = np.fft.rfft(x[:, live], n=size, axis=0)
    acov = np.fft.irfft(spectrum * np.conj(spectrum), n=size, axis=0)[:n] / n
    rho = acov / acov[0]
    pairs = rho[0 : n - 1 : 2][: (n - 1) // 2] + rho[1:n:2][: (n - 1) // 2]
    positive = np.cumprod(pairs > 0, axis=0).astype(bool)
    tau = -1.0 + 2.0 * np.where(positive, pairs, 0.0).sum(axis=0)
    out[live] = n / np.maximum(tau, 1.0 / n)
    return np.minimum(out, float(n) * np.log10(max(n, 10)))


def _initial_state(local: LocalNetwork, options: SamplerOptions):  # type: ignore[no-untyped-def]
    S = kernel_arrays(local)
    D = new_state(S, seed_state(options.seed))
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
    return S, D


def _run_chain(local, options, progress, step):  # type: ignore[no-untyped-def]
    S, D = _initial_state(local, options)
    n_var = local.n_variables
    total = options.burn_in + options.samples
    chain = np.zeros((options.samples, n_var), dtype=np.int8)
    scratch = np.zeros((min(options.burn_in, 64), n_var), dtype=np.int8)
    done = 0
    while done < options.burn_in:
        rows = min(len(scratch), options.burn_in - done)
        step(S, D, scratch[:rows], 0)
        done += rows
        if progress is not None:
            progress(done, total)
    batch = 64
    for start in range(0, options.samples, batch):
        stop = min(options.samples, start + batch)
        step(S, D, chain[:stop], start)
        if progress is not None:
            progress(options.burn_in + stop, total)
    return LocalSolution(
        marginals=chain.mean(axis=0) if options.samples else np.full(n_var, np.nan),
        state=D[X].copy(),
        effective_samples=effective_sample_size(chain),
        unsatisfied_hard=int(D[CNT][1]),
        chain=chain,
    )


def run_mcsat(
    local: LocalNetwork, options: SamplerOptions, progress: Progress = None
) -> LocalSolution:
    walk = options.walk_steps if options.walk_steps is not None else 2 * local.n_variables + 10

    def step(S, D, chain, first):  # type: ignore[no-untyped-def]
        mcsat_iterations(S, D, chain, first, walk)

    return _run_chain(local, options, progress, step)


def run_gibbs(
    local: LocalNetwork, options: SamplerOptions, progress: Progress = None
) -> LocalSolution:
    return _run_chain(local, options, progress, gibbs_sweeps)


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
