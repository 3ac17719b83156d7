"""The conditional log-likelihood of the query rows, fitted: all of them and fold by fold.

:mod:`mlncla.structure.discriminative` scores a candidate template by
``CLL(w) = - sum_l a_l softplus(Delta_l . w)`` held out over folds, with the discriminative
prior N(0, sigma^2); this module fits it. :func:`newton` maximises it by Newton's method
whose steps are solved by conjugate gradients on sparse products (no dense Hessian: a
template has hundreds to thousands of formulas).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csc_matrix, csr_matrix

from mlncla.numeric import logistic, softplus
from mlncla.structure.scoring import PllState, backtrack

__all__ = ["Folds", "fit_free", "newton"]


class Folds:
    """The CLL of the query rows, on all of them and held out fold by fold."""

    def __init__(self, state: PllState, fold_of_row: NDArray[np.int64], folds: int) -> None:
        self.state = state
        self.fold_of_row = fold_of_row
        self.folds = folds
        self.weights = tuple(np.array(state.weights) for _ in range(folds))
        self.value, self.weights = self.held_out(state.delta.tocsc(), self.weights)

    @property
    def z(self) -> list[NDArray[np.float64]]:
        """Per fold, Delta times the fold's weights (every row)."""
        return [np.asarray(self.state.delta @ w) for w in self.weights]

    def held_out(
        self, delta: csc_matrix, starts: Sequence[NDArray[np.float64]]
    ) -> tuple[float, tuple[NDArray[np.float64], ...]]:
        """Sum over folds of the fold's CLL with weights fitted on the other folds."""
        free = np.append(self.state.free, np.ones(delta.shape[1] - self.state.n_formulas, bool))
        delta = delta.tocsr()
        total, fitted = 0.0, []
        for fold in range(self.folds):
            train = self.fold_of_row != fold
            weights = fit_free(
                delta[train], self.state.atom_weight[train], starts[fold], free, self.state.stdev
            )
            held = ~train
            z = np.asarray(delta[held] @ weights)
            total -= float(np.dot(self.state.atom_weight[held], softplus(z)))
            fitted.append(weights)
        return total, tuple(fitted)


def _conjugate_gradients(
    a: csr_matrix, a_t: csr_matrix, precision: float, g: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Solve (precision I + a^T a) x = g (symmetric positive definite), inexactly.

    Conjugate gradients preconditioned by the diagonal (the columns' scales differ by
    orders of magnitude), to a relative residual min(0.1, sqrt|g|) (Eisenstat & Walker's
    forcing term: loose far from the optimum, tight near it, so Newton's method still
    converges superlinearly).
    """
    norm = float(np.linalg.norm(g))
    tolerance = min(0.1, np.sqrt(norm)) * norm
    inverse_diagonal = 1.0 / (np.asarray(a.multiply(a).sum(axis=0)).ravel() + precision)
    x = np.zeros_like(g)
    r = np.array(g, dtype=np.float64)
    y = inverse_diagonal * r
    p = y.copy()
    ry = float(np.dot(r, y))
    for _ in range(10 * len(g) + 10):
        if float(np.linalg.norm(r)) <= tolerance:
            break
        q = a_t @ (a @ p) + precision * p
        alpha = ry / float(np.dot(p, q))
        x += alpha * p
        r -= alpha * q
        y = inverse_diagonal * r
        ry, previous = float(np.dot(r, y)), ry
        p = y + (ry / previous) * p
    return x


def fit_free(
    matrix: csr_matrix,
    atom_weight: NDArray[np.float64],
    start: NDArray[np.float64],
    free: NDArray[np.bool_],
    stdev: float,
) -> NDArray[np.float64]:
    """All weights, the free ones fitted (the others enter as a fixed offset)."""
    offset = np.asarray(matrix[:, ~free] @ start[~free]) if (~free).any() else 0.0
    x, _ = newton(
        matrix[:, free].tocsr(), atom_weight, offset + np.zeros(matrix.shape[0]), start[free], stdev
    )
    weights = np.array(start, dtype=np.float64)
    weights[free] = x
    return weights


def newton(
    matrix: csr_matrix,
    atom_weight: NDArray[np.float64],
    offset: NDArray[np.float64],
    start: NDArray[np.float64],
    stdev: float,
    max_steps: int = 100,
) -> tuple[NDArray[np.float64], float]:
    """argmax and max of  f(x) = -sum_l a_l softplus(offset_l + M_l x) - |x|^2 / (2 sigma^2).

    Newton's method with a backtracking line search (f is strictly concave); the step
    solves (lambda I + A^T A) step = g, with A = diag(sqrt(c)) M and c the logistic
    curvatures, by conjugate gradients on sparse products: no dense Hessian (a template
    has hundreds to thousands of formulas) and no multi-threaded dense algebra, which
    costs ten times the CPU on a shared machine.
    """
    precision = 1.0 / stdev**2
    matrix_t = matrix.T.tocsr()

    def value(x: NDArray[np.float64]) -> float:
        t = offset + matrix @ x
        return -float(np.dot(atom_weight, softplus(t))) - 0.5 * precision * float(np.dot(x, x))

    x = np.array(start, dtype=np.float64)
    current = value(x)
    for _ in range(max_steps):
        s = logistic(offset + matrix @ x)
        g = -(matrix_t @ (atom_weight * s)) - precision * x
        a = csr_matrix(matrix.multiply(np.sqrt(atom_weight * s * (1 - s))[:, None]))
        step = _conjugate_gradients(a, a.T.tocsr(), precision, g)
        slope = float(np.dot(g, step))
        if slope < 1e-10:  # the Newton decrement: converged
            break
        moved = backtrack(value, x, step, current, slope)
        if moved is None:
            break
        x, current = moved
    return x, current
