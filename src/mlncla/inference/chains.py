"""Several chains of one sampler, and their diagnostics from running statistics.

The driver (NumPyro's split: the kernel only moves a world) runs ``chains`` chains from
seeds derived from the one seed, each with its own burn-in, and keeps for every variable
only running sums of its Rao-Blackwellised conditional probability (see
:mod:`mlncla.inference.conditionals`): per chain half (for split-R-hat) and per batch (for
the batch-means effective sample size). Memory is O(chains x batches x variables), not
O(samples x variables); the worlds themselves are kept only when asked (``keep_chain``,
for learning's sufficient statistics).

* **Split-R-hat** (Gelman et al., *Bayesian Data Analysis*, 3rd ed., 11.4): each chain's
  kept samples are split in halves; with W the mean within-half variance, B/n the variance
  of the half means and n the half length, R = sqrt(((n - 1)/n W + B/n) / W). A small
  variance floor (1e-4, a standard deviation of 0.01 in probability) is added to both,
  so chains that agree to within 0.01 on an atom pinned near 0 or 1 are not flagged.
* **Effective sample size** by batch means over all chains' batches (B_total batches):
  Var(mean) ~ var(batch means) / B_total, and n_eff = p(1 - p) / Var(mean) -- the number of
  independent indicator draws that would give the same standard error, capped at the
  number of samples (so a tolerance 4 sqrt(p(1 - p) / n_eff) never gets tighter than the
  sampler's own draws justify).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mlncla.numeric import logistic

__all__ = ["ChainStatistics", "chain_seeds", "effective_sample_size", "split_rhat"]

VARIANCE_FLOOR = 1e-4
BATCHES_PER_CHAIN = 20


def chain_seeds(seed: int | None, chains: int) -> list[NDArray[np.uint64]]:
    """One SplitMix64 state per chain, derived from ``seed`` (fresh entropy if ``None``)."""
    children = np.random.SeedSequence(seed).spawn(chains)
    return [child.generate_state(1, dtype=np.uint64) for child in children]


@dataclass(eq=False)
class ChainStatistics:
    """Running sums of per-sample values (one row per kept sample) of several chains."""

    chains: int
    per_chain: int
    n_variables: int

    def __post_init__(self) -> None:
        shape = (self.chains, 2, self.n_variables)
        self.half_sum = np.zeros(shape)
        self.half_square = np.zeros(shape)
        self.half_count = np.zeros((self.chains, 2), dtype=np.int64)
        self.batches = min(BATCHES_PER_CHAIN, self.per_chain)
        self.batch_sum = np.zeros((self.chains, self.batches, self.n_variables))
        self.batch_count = np.zeros((self.chains, self.batches), dtype=np.int64)
        self.complement_sum = np.zeros(self.n_variables)

    def add(self, chain: int, first_row: int, log_odds: NDArray[np.float64]) -> None:
        """Rows ``first_row ..`` of chain ``chain``'s kept samples, as conditional log-odds."""
        values = logistic(log_odds)
        # P(x = 0 | rest) summed on its own: 1 - mean(P(x = 1 | rest)) would cancel to 0.
        self.complement_sum += logistic(-log_odds).sum(axis=0)
        rows = np.arange(first_row, first_row + len(values))
        half = (rows >= self.per_chain // 2).astype(np.int64)
        batch = rows * self.batches // self.per_chain
        for h in np.unique(half):
            part = values[half == h]
            self.half_sum[chain, h] += part.sum(axis=0)
            self.half_square[chain, h] += (part * part).sum(axis=0)
            self.half_count[chain, h] += len(part)
        for b in np.unique(batch):
            part = values[batch == b]
            self.batch_sum[chain, b] += part.sum(axis=0)
            self.batch_count[chain, b] += len(part)

    @property
    def samples(self) -> int:
        """The number of kept samples added so far, over all chains."""
        return int(self.half_count.sum())

    def mean(self) -> NDArray[np.float64]:
        """The mean conditional probability P(x = 1 | rest) of each variable over all kept
        samples (the Rao-Blackwellised marginal); zeros before any sample.
        """
        return np.asarray(self.half_sum.sum(axis=(0, 1)) / max(self.samples, 1))

    def log_odds(self) -> NDArray[np.float64]:
        """log(mean P(x = 1 | rest)) - log(mean P(x = 0 | rest)), accurate near 0 and 1."""
        n = max(self.samples, 1)
        with np.errstate(divide="ignore"):
            return np.asarray(
                np.log(self.half_sum.sum(axis=(0, 1)) / n) - np.log(self.complement_sum / n)
            )

    def effective_samples(self) -> NDArray[np.float64]:
        """Batch-means n_eff per variable (see the module text)."""
        n = float(self.samples)
        used = self.batch_count > 0
        means = self.batch_sum[used] / self.batch_count[used][:, None]
        if len(means) < 2:
            return np.full(self.n_variables, n)
        p = self.mean()
        variance_of_mean = means.var(axis=0, ddof=1) / len(means)
        spread = p * (1.0 - p)
        with np.errstate(divide="ignore", invalid="ignore"):
            n_eff = np.where(variance_of_mean > 0, spread / variance_of_mean, n)
        return np.asarray(np.clip(np.nan_to_num(n_eff, nan=n), 1.0, n))

    def rhat(self) -> NDArray[np.float64]:
        """Split-R-hat per variable (see the module text)."""
        count = self.half_count.reshape(-1)
        sums = self.half_sum.reshape(-1, self.n_variables)
        squares = self.half_square.reshape(-1, self.n_variables)
        keep = count >= 2
        if keep.sum() < 2:
            return np.ones(self.n_variables)
        count, sums, squares = count[keep], sums[keep], squares[keep]
        means = sums / count[:, None]
        within = (squares - count[:, None] * means * means) / (count[:, None] - 1)
        return split_rhat(means, np.maximum(within, 0.0), int(count.min()))


def split_rhat(
    means: NDArray[np.float64], variances: NDArray[np.float64], length: int
) -> NDArray[np.float64]:
    """R-hat from (half-chains x variables) means and within variances of ``length`` rows.

    >>> import numpy as np
    >>> round(float(split_rhat(np.array([[0.4], [0.6]]), np.array([[0.2], [0.2]]), 100)[0]), 3)
    1.044
    """
    w = variances.mean(axis=0)
    between = means.var(axis=0, ddof=1)
    pooled = (length - 1) / length * w + between
    return np.asarray(np.sqrt((pooled + VARIANCE_FLOOR) / (w + VARIANCE_FLOOR)))


def effective_sample_size(chain: NDArray[np.integer] | NDArray[np.floating]) -> NDArray[np.float64]:
    """Per column of a stored (samples x columns) chain: Geyer's initial positive sequence.

    For callers that keep their samples anyway (learning's count matrices); the driver
    itself uses the running batch means of :class:`ChainStatistics`.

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
    capped: NDArray[np.float64] = np.minimum(out, float(n) * np.log10(max(n, 10)))
    return capped


def batches(total: int, size: int = 64) -> list[tuple[int, int]]:
    """``[(start, stop), ...]`` covering ``range(total)`` in pieces of at most ``size``."""
    return [(start, min(total, start + size)) for start in range(0, total, size)]


def per_chain_samples(samples: int, chains: int) -> int:
    """Kept samples per chain: ``samples`` in total, rounded up to a multiple of chains."""
    return max(1, math.ceil(samples / chains))
