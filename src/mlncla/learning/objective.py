"""Objectives as pure functions of the weights, a Gaussian prior, and fixed weights.

An objective is maximised. It provides ``value_and_gradient(w)``, ``hessian_vector(w, v)``,
``hessian_diagonal(w)`` and the dense ``hessian_matrix(w)``; :class:`Penalized` adds the
log-density of a Gaussian prior N(mean, stdev^2) and restricts the problem to the free
weights (neither hard nor fixed).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = ["Objective", "Penalized"]


class Objective(Protocol):
    """A function of the weight vector to maximise, with its first and second derivatives."""

    def value_and_gradient(self, w: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        """The objective's value at ``w`` and its gradient with respect to ``w``."""
        ...

    def hessian_vector(self, w: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """The product of the Hessian at ``w`` with the vector ``v``."""
        ...

    def hessian_diagonal(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        """The diagonal of the Hessian at ``w``."""
        ...

    def hessian_matrix(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        """The dense Hessian matrix at ``w`` (weights x weights)."""
        ...


@dataclass(frozen=True, eq=False)
class Penalized:
    """``objective(w) - sum_i (w_i - mean_i)^2 / (2 stdev_i^2)`` over the free weights.

    ``stdev`` may be a scalar or one value per formula (the ``bayes`` strategy of the
    cumulative learner tightens the prior of well-supported formulas). With ``precision``
    (a matrix over the free weights) the prior is N(mean, precision^-1) instead:
    ``objective(w) - (x - mean)' precision (x - mean) / 2`` (the full-matrix Laplace prior).
    """

    objective: Objective
    full: NDArray[np.float64]  # all weights; the free ones are overwritten
    free: NDArray[np.int64]
    mean: NDArray[np.float64]  # per formula
    stdev: NDArray[np.float64]  # per formula
    precision: NDArray[np.float64] | None = None  # free x free; replaces stdev when given

    def expand(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """All weights: a copy of ``full`` with the free weights set to ``x``."""
        w: NDArray[np.float64] = self.full.copy()
        w[self.free] = x
        return w

    def value_and_gradient(self, x: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        """The objective plus the log prior at the free weights ``x``, and its gradient over the
        free weights."""
        w = self.expand(x)
        value, gradient = self.objective.value_and_gradient(w)
        offset = x - self.mean[self.free]
        if self.precision is None:
            d = offset / self.stdev[self.free] ** 2
        else:
            d = self.precision @ offset
        prior = 0.5 * float(np.dot(offset, d))
        return value - prior, gradient[self.free] - d

    def hessian_vector(self, x: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """The penalized Hessian at ``x`` (free x free) times ``v``."""
        full_v = np.zeros_like(self.full)
        full_v[self.free] = v
        hv = self.objective.hessian_vector(self.expand(x), full_v)[self.free]
        if self.precision is not None:
            return hv - self.precision @ v
        return hv - v / self.stdev[self.free] ** 2

    def hessian_diagonal(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """The diagonal of the penalized Hessian at the free weights ``x``."""
        diagonal = self.objective.hessian_diagonal(self.expand(x))[self.free]
        return diagonal - self._prior_precision_diagonal()

    def hessian_matrix(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """The dense penalized Hessian at the free weights ``x`` (free x free)."""
        full = self.objective.hessian_matrix(self.expand(x))
        prior = (
            np.diag(1.0 / self.stdev[self.free] ** 2) if self.precision is None else self.precision
        )
        return full[np.ix_(self.free, self.free)] - prior

    def _prior_precision_diagonal(self) -> NDArray[np.float64]:
        if self.precision is None:
            return 1.0 / self.stdev[self.free] ** 2
        return np.asarray(np.diag(self.precision), dtype=np.float64)

    def gradient_error(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Standard error of the gradient: 0 when it is exact, >0 when it is sampled."""
        estimate = getattr(self.objective, "gradient_error", None)
        if estimate is None:
            return np.zeros_like(x)
        return np.asarray(estimate(self.expand(x))[self.free], dtype=np.float64)
