"""Scores of candidate clauses: weighted pseudo-log-likelihood after re-learning weights.

With Delta the atoms x formulas flip-delta matrix of the current MLN (``learning.pll``),
atom weights a and weights w (z = Delta w), the penalized WPLL is

    S(w) = - sum_l a_l softplus(z_l) - sum_i w_i^2 / (2 sigma^2)

and a candidate clause c with column d gains  max S([Delta d] [w; v]) - S(w*). Two
estimates, the first a lower bound of the second:

* :meth:`PllState.screen` -- only v, the candidate's own weight, learned (every other
  fixed), by safeguarded Newton steps vectorized over thousands of candidates at once;
* :meth:`PllState.relearn_with` -- v and the weights of the formulas sharing an atom with
  c (its neighbours) learned, by Newton's method on the rows those formulas touch; the
  rest of z enters as a fixed offset. Adding c applies exactly this change
  (:meth:`PllState.add`), so the weights stay warm and the score is the one the search saw;
  :meth:`PllState.fit` re-learns every weight (L-BFGS, as the weight learner).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csc_matrix, csr_matrix, hstack

from mlncla.learning.objective import Penalized
from mlncla.learning.optimizers import OPTIMIZERS, OptimizerOptions
from mlncla.learning.pll import PseudoLikelihood, flip_deltas
from mlncla.model.evidence import Evidence
from mlncla.model.mln import MLN
from mlncla.numeric import logistic, softplus
from mlncla.structure.columns import RowLayout, row_layout

__all__ = ["PllState", "Relearned", "maximize"]

TIGHT = OptimizerOptions(max_iterations=1000, gradient_tolerance=1e-6)
_NEWTON_STEPS = 8  # screening
_MAX_STEP = 2.0
_DENSE_LIMIT = 400  # neighbourhoods up to this size use dense Newton, larger ones L-BFGS


@dataclass(frozen=True, eq=False)
class Relearned:
    """A local re-learning: its gain, the neighbours' new weights, the new weight."""

    gain: float
    formulas: NDArray[np.int64]
    weights: NDArray[np.float64]
    weight: float  # of the added column (0 for a removal)
    rows: NDArray[np.int64]  # the rows it depends on: valid while their z is unchanged


@dataclass(frozen=True, eq=False)
class PllState:
    """The current MLN as the search scores it: Delta, weights, which weights are free."""

    delta: csr_matrix  # rows x formulas
    atom_weight: NDArray[np.float64]
    weights: NDArray[np.float64]
    free: NDArray[np.bool_]
    stdev: float
    z: NDArray[np.float64] = field(init=False, repr=False)
    value: float = field(init=False)
    delta_csc: csc_matrix = field(init=False, repr=False)

    def __post_init__(self) -> None:
        z = np.asarray(self.delta @ self.weights, dtype=np.float64)
        w = self.weights[self.free]
        value = -float(np.dot(self.atom_weight, softplus(z))) - float(np.dot(w, w)) / (
            2 * self.stdev**2
        )
        object.__setattr__(self, "z", z)
        object.__setattr__(self, "value", value)
        object.__setattr__(self, "delta_csc", self.delta.tocsc())

    @classmethod
    def from_worlds(
        cls,
        mln: MLN,
        worlds: Sequence[Evidence],
        predicates: Sequence[str],
        *,
        free: NDArray[np.bool_],
        weighting: str = "predicate",
        stdev: float = 100.0,
    ) -> tuple[PllState, RowLayout]:
        """The state of ``mln`` (expanded against the worlds' signature) at its weights,
        and the row layout: the same Delta as ``PseudoLikelihood.from_worlds``."""
        triples = [flip_deltas(mln, world) for world in worlds]
        layout = row_layout(worlds, predicates, [t[3] for t in triples], weighting)
        rows, columns, values = [], [], []
        for (atoms, formulas, deltas, _), mapping in zip(triples, layout.row_of_atom, strict=True):
            row = mapping[atoms]
            keep = row >= 0
            rows.append(row[keep])
            columns.append(formulas[keep])
            values.append(deltas[keep])
        delta = csr_matrix(
            (np.concatenate(values), (np.concatenate(rows), np.concatenate(columns))),
            shape=(layout.size, len(mln)),
        )
        delta.sum_duplicates()
        state = cls(delta, layout.atom_weight, np.array(mln.weights), np.array(free), stdev)
        return state, layout

    @property
    def n_formulas(self) -> int:
        """The number of formulas (columns of Delta)."""
        return int(self.delta.shape[1])

    def fit(self, options: OptimizerOptions = TIGHT) -> PllState:
        """Every free weight re-learned by L-BFGS, warm-started from the current ones."""
        free = np.flatnonzero(self.free).astype(np.int64)
        n = self.n_formulas
        problem = Penalized(
            PseudoLikelihood(self.delta, self.atom_weight),
            np.array(self.weights, dtype=np.float64),
            free,
            np.zeros(n),
            np.full(n, self.stdev),
        )
        found = OPTIMIZERS.get("lbfgs")(problem, self.weights[free], options, None)
        return PllState(
            self.delta, self.atom_weight, problem.expand(found.x), self.free, self.stdev
        )

    # -- screening -----------------------------------------------------------------------
    def screen(self, batch: csc_matrix) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Gain and weight of each column of ``batch`` when only its own weight is learned.

        Safeguarded Newton steps on the concave one-dimensional problems, all at once;
        columns drop out as they converge.
        """
        n = int(batch.shape[1])
        rows, d = batch.indices, batch.data
        owner = np.repeat(np.arange(n), np.diff(batch.indptr))
        z = self.z[rows]
        a = self.atom_weight[rows]
        precision = 1.0 / self.stdev**2
        base = np.bincount(owner, a * softplus(z), minlength=n)
        v = np.zeros(n)
        best_v, best = np.zeros(n), np.zeros(n)
        active = np.ones(n, dtype=bool)
        for _ in range(_NEWTON_STEPS):
            s = logistic(z + d * v[owner])
            g = -np.bincount(owner, a * d * s, minlength=n) - precision * v
            h = -np.bincount(owner, a * d * d * s * (1 - s), minlength=n) - precision
            step = np.clip(-g / h, -_MAX_STEP, _MAX_STEP)
            moving = active & (np.abs(step) > 1e-6)
            if not moving.any():
                break
            v = np.where(moving, v + step, v)
            keep = moving[owner]
            if not keep.all():
                owner, z, a, d = owner[keep], z[keep], a[keep], d[keep]
            active = moving
            moved = np.bincount(owner, a * softplus(z + d * v[owner]), minlength=n)
            value = np.where(moving, base - moved - 0.5 * precision * v * v, -np.inf)
            better = value > best
            best_v[better], best[better] = v[better], value[better]
        return best, best_v

    # -- local re-learning ---------------------------------------------------------------
    def relearn_with(self, rows: NDArray[np.int64], values: NDArray[np.float64]) -> Relearned:
        """Add a column (rows, values) and re-learn it with its neighbours' weights."""
        return self._relearn(rows, values, None)

    def relearn_without(self, formula: int) -> Relearned:
        """Remove a formula and re-learn its neighbours' weights."""
        start, stop = self.delta_csc.indptr[formula], self.delta_csc.indptr[formula + 1]
        rows = self.delta_csc.indices[start:stop].astype(np.int64)
        return self._relearn(rows, np.zeros(0), formula)

    def _relearn(
        self, rows: NDArray[np.int64], values: NDArray[np.float64], drop: int | None
    ) -> Relearned:
        touched = np.unique(self.delta[rows].indices) if len(rows) else np.zeros(0, np.int64)
        neighbours = touched[self.free[touched]].astype(np.int64)
        if drop is not None:
            neighbours = neighbours[neighbours != drop]
        sub_rows = np.union1d(rows, self.delta_csc[:, neighbours].indices).astype(np.int64)
        block = self.delta[sub_rows][:, neighbours].tocsr()
        offset = self.z[sub_rows] - block @ self.weights[neighbours]
        start = self.weights[neighbours]
        before = float(np.dot(start, start))
        if drop is not None:
            dropped = np.asarray(self.delta[sub_rows][:, [drop]].toarray()).ravel()
            offset = offset - dropped * self.weights[drop]
            if self.free[drop]:
                before += float(self.weights[drop]) ** 2
        before_value = -float(
            np.dot(self.atom_weight[sub_rows], softplus(self.z[sub_rows]))
        ) - before / (2 * self.stdev**2)
        if drop is None:
            position = np.searchsorted(sub_rows, rows)
            column = csr_matrix(
                (values, (position, np.zeros(len(rows), dtype=np.int64))),
                shape=(len(sub_rows), 1),
            )
            block = hstack([block, column], format="csr")
            start = np.append(start, 0.0)
        x, after_value = maximize(block, self.atom_weight[sub_rows], offset, start, self.stdev)
        weight = float(x[-1]) if drop is None else 0.0
        kept = x[: len(neighbours)]
        return Relearned(after_value - before_value, neighbours, kept, weight, sub_rows)

    def add(
        self, rows: NDArray[np.int64], values: NDArray[np.float64], change: Relearned
    ) -> PllState:
        """The state with the column added and ``change`` (from :meth:`relearn_with`)."""
        column = csr_matrix(
            (values, (rows, np.zeros(len(rows), dtype=np.int64))), shape=(self.delta.shape[0], 1)
        )
        weights = np.array(self.weights, dtype=np.float64)
        weights[change.formulas] = change.weights
        return PllState(
            hstack([self.delta, column], format="csr"),
            self.atom_weight,
            np.append(weights, change.weight),
            np.append(self.free, True),
            self.stdev,
        )

    def with_columns(
        self,
        rows: Sequence[NDArray[np.int64]],
        values: Sequence[NDArray[np.float64]],
        count: int,
    ) -> PllState:
        """The state with ``count`` columns (rows, values) added, free, at weight 0."""
        owner = np.repeat(np.arange(count), [len(r) for r in rows])
        columns = csr_matrix(
            (np.concatenate(values), (np.concatenate(rows), owner)),
            shape=(self.delta.shape[0], count),
        )
        return PllState(
            hstack([self.delta, columns], format="csr"),
            self.atom_weight,
            np.append(self.weights, np.zeros(count)),
            np.append(self.free, np.ones(count, dtype=bool)),
            self.stdev,
        )

    def remove(self, formula: int, change: Relearned) -> PllState:
        """The state without the formula and with ``change`` (from :meth:`relearn_without`)."""
        weights = np.array(self.weights, dtype=np.float64)
        weights[change.formulas] = change.weights
        keep = np.delete(np.arange(self.n_formulas), formula)
        return PllState(
            self.delta[:, keep].tocsr(),
            self.atom_weight,
            weights[keep],
            self.free[keep],
            self.stdev,
        )


def maximize(
    matrix: csr_matrix,
    atom_weight: NDArray[np.float64],
    offset: NDArray[np.float64],
    start: NDArray[np.float64],
    stdev: float,
) -> tuple[NDArray[np.float64], float]:
    """argmax and max of -sum a softplus(offset + M x) - |x|^2 / (2 stdev^2).

    Newton's method with a backtracking line search (the problem is strictly concave);
    L-BFGS (the weight learner's) for neighbourhoods too large for a dense Hessian.
    """
    precision = 1.0 / stdev**2

    def value(x: NDArray[np.float64]) -> float:
        t = offset + matrix @ x
        return -float(np.dot(atom_weight, softplus(t))) - 0.5 * precision * float(np.dot(x, x))

    k = len(start)
    if k > _DENSE_LIMIT:
        extra = csr_matrix(offset.reshape(-1, 1))
        problem = Penalized(
            PseudoLikelihood(hstack([matrix, extra], format="csr"), atom_weight),
            np.append(start, 1.0),
            np.arange(k, dtype=np.int64),
            np.zeros(k + 1),
            np.full(k + 1, stdev),
        )
        found = OPTIMIZERS.get("lbfgs")(problem, start, TIGHT, None)
        return found.x, value(found.x)
    x = np.array(start, dtype=np.float64)
    current = value(x)
    matrix_t = matrix.T.tocsr()
    for _ in range(50):
        s = logistic(offset + matrix @ x)
        g = -(matrix_t @ (atom_weight * s)) - precision * x
        if not np.any(np.abs(g) > 1e-7):
            break
        curvature = atom_weight * s * (1 - s)
        hessian = (matrix_t @ matrix.multiply(curvature[:, None]).tocsr()).toarray()
        hessian[np.diag_indices(k)] += precision
        step = np.linalg.solve(hessian, g)
        slope = float(np.dot(g, step))
        moved = backtrack(value, x, step, current, slope)
        if moved is None:
            break
        x, current = moved
    return x, current


def backtrack(
    value: Callable[[NDArray[np.float64]], float],
    x: NDArray[np.float64],
    step: NDArray[np.float64],
    current: float,
    slope: float,
) -> tuple[NDArray[np.float64], float] | None:
    """The first point ``x + t step``, t = 1, 1/2, 1/4, ..., whose ``value`` rises by at
    least 1e-4 t ``slope`` (Armijo's condition for a maximisation), with its value; None
    when t falls below 1e-10 first."""
    t = 1.0
    while t > 1e-10:
        trial = x + t * step
        trial_value = value(trial)
        if trial_value >= current + 1e-4 * t * slope:
            return trial, trial_value
        t *= 0.5
    return None
