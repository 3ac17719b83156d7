"""Conditional likelihood gradients from MC-SAT samples, for components too large to
enumerate (Singla & Domingos 2005; Lowd & Domingos 2007).

At weights w, MC-SAT draws worlds of the query atoms given the evidence; with n(s) the
formula counts of sample s,

    gradient ~ n(y) - mean_s n(s),   Hessian ~ - Cov_s[n(s)]

The log-likelihood itself is not available (log Z is intractable), so ``value`` is NaN
and the optimizers judge steps by the gradient (see ``optimizers.py``). Samples are
drawn once per distinct w and cached, and the seed advances per evaluation so a run is
reproducible.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix

from mlncla.inference.algorithms import SamplerOptions, run_mcsat
from mlncla.inference.subnetwork import LocalNetwork

__all__ = ["SampledConditionalLikelihood"]


def sample_counts(
    local: LocalNetwork, to_formula: csr_matrix, chain: NDArray[np.int8]
) -> NDArray[np.float64]:
    """Formula counts of each sampled world: (samples x formulas)."""
    if local.n_factors == 0:
        return np.zeros((len(chain), to_formula.shape[1]))
    lit_true = chain[:, local.literal_variable] == local.literal_positive[None, :]
    clause_true = np.logical_or.reduceat(lit_true, local.clause_literal_ptr[:-1], axis=1)
    factor_true = np.logical_and.reduceat(clause_true, local.factor_clause_ptr[:-1], axis=1)
    return np.asarray((to_formula.T @ factor_true.T.astype(np.float64)).T)


@dataclass(eq=False)
class SampledConditionalLikelihood:
    """The conditional log-likelihood of a component too large to enumerate, its gradient and
    Hessian estimated from MC-SAT samples (see the module); its value is NaN.

    Attributes
    ----------
    local
        The component's network, built with unit weights (factor weights are
        multiplicities).
    factor_formula
        The formula of each factor.
    observed_counts
        The formula counts of the training world.
    n_formulas
        The number of formulas (the length of the weight vector).
    samples, burn_in, seed
        MC-SAT's settings; the seed advances by one per new weight vector.
    """

    local: LocalNetwork  # built with unit weights: factor weights are multiplicities
    factor_formula: NDArray[np.int64]
    observed_counts: NDArray[np.float64]
    n_formulas: int
    samples: int = 200
    burn_in: int = 20
    seed: int = 0
    _to_formula: csr_matrix = field(init=False, repr=False)
    _cache_key: bytes = field(init=False, default=b"", repr=False)
    _cache: NDArray[np.float64] = field(init=False, repr=False)
    _evaluations: int = field(init=False, default=0, repr=False)

    def __post_init__(self) -> None:
        n_factors = self.local.n_factors
        self._to_formula = csr_matrix(
            (self.local.factor_weight, (np.arange(n_factors), self.factor_formula)),
            shape=(n_factors, self.n_formulas),
        )
        self._cache = np.zeros((0, self.n_formulas))

    @classmethod
    def for_training(
        cls,
        local: LocalNetwork,
        factor_formula: NDArray[np.int64],
        truth: NDArray[np.int8],
        n_formulas: int,
        *,
        samples: int,
        seed: int,
    ) -> SampledConditionalLikelihood:
        """With the observed counts of the training assignment ``truth`` of the variables."""
        part = cls(
            local, factor_formula, np.zeros(n_formulas), n_formulas, samples=samples, seed=seed
        )
        part.observed_counts = sample_counts(local, part._to_formula, truth[None, :])[0]
        return part

    def _counts(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        key = w.tobytes()
        if key != self._cache_key:
            weighted = replace(
                self.local, factor_weight=w[self.factor_formula] * self.local.factor_weight
            )
            options = SamplerOptions(
                samples=self.samples, burn_in=self.burn_in, seed=self.seed + self._evaluations
            )
            self._evaluations += 1
            solution = run_mcsat(weighted, options)
            assert solution.chain is not None
            self._cache = sample_counts(self.local, self._to_formula, solution.chain)
            self._cache_key = key
        return self._cache

    def value_and_gradient(self, w: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        """NaN (the likelihood is not available) and the estimated gradient: observed counts minus
        the sample mean of the counts."""
        counts = self._counts(w)
        return float("nan"), self.observed_counts - counts.mean(axis=0)

    def gradient_error(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        """Standard error of each gradient entry (samples treated as independent)."""
        counts = self._counts(w)
        return np.asarray(counts.std(axis=0, ddof=1) / np.sqrt(len(counts)), dtype=np.float64)

    def hessian_vector(self, w: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """Minus the sample covariance of the counts at ``w``, times ``v``."""
        counts = self._counts(w)
        centred = counts - counts.mean(axis=0)
        return -np.asarray(centred.T @ (centred @ v), dtype=np.float64) / max(len(counts) - 1, 1)

    def hessian_matrix(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        """Minus the sample covariance matrix of the formula counts at ``w``."""
        counts = self._counts(w)
        return -np.atleast_2d(np.cov(counts, rowvar=False, ddof=1)).astype(np.float64)

    def hessian_diagonal(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        """Minus the sample variance of each formula's count at ``w``."""
        counts = self._counts(w)
        return -np.asarray(counts.var(axis=0, ddof=1), dtype=np.float64)
