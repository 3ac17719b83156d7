"""Conditional log-likelihood of the query predicates given the evidence, exactly.

For a training world (x, y) with query atoms y, split into components given x:

    log P(y | x) = sum_c [ n_c(y) . w - log Z_c(w) ]
    gradient      = sum_c [ n_c(y) - E_w[n_c] ]
    Hessian       = - sum_c Cov_w[n_c]

Factors decided by the evidence add the same amount to every world and cancel. All the
enumeration happens once, in :func:`~mlncla.learning.world_counts.world_counts`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix, vstack

from mlncla.errors import HardConstraintError, InferenceError
from mlncla.grounding import find_components, ground
from mlncla.inference.subnetwork import select_components
from mlncla.learning.data import hide
from mlncla.learning.world_counts import world_counts
from mlncla.model.evidence import Evidence
from mlncla.model.mln import MLN

__all__ = ["ConditionalLikelihood"]


@dataclass(frozen=True, eq=False)
class ConditionalLikelihood:
    """Exact CLL over all training worlds, as pure functions of the weights."""

    counts: csr_matrix  # rows: every world of every component; columns: formulas
    component_of_row: NDArray[np.int64]
    row_offset: NDArray[np.int64]
    impossible: NDArray[np.bool_]
    observed_rows: NDArray[np.int64]
    observed_counts: NDArray[np.float64]
    aggregate: csr_matrix  # components x rows, ones: sums rows per component
    n_formulas: int

    @classmethod
    def from_worlds(
        cls,
        mln: MLN,
        worlds: Sequence[Evidence],
        query: Sequence[str],
        *,
        exact_max_atoms: int = 20,
    ) -> ConditionalLikelihood:
        """Enumerate the query worlds of every training world once.

        Raises
        ------
        InferenceError
            A component is too large to enumerate (use MC-SAT-based learning).
        HardConstraintError
            A training world violates a hard formula.
        """
        matrices, comp_rows, offsets, impossible, observed = [], [], [], [], []
        base_row = 0
        base_comp = 0
        for world in worlds:
            network = ground(mln, hide(world, query))
            components = find_components(network)
            if components.count and int(components.sizes.max()) > exact_max_atoms:
                raise InferenceError(
                    f"a component of the training data has {int(components.sizes.max())} "
                    f"unknown query atoms, more than exact_max_atoms={exact_max_atoms}",
                    hint="raise exact_max_atoms (at most 20 for learning), or use fewer "
                    "links between query atoms",
                )
            n = len(network.mln)
            local = select_components(network, components, np.arange(components.count), np.ones(n))
            counts = world_counts(local, network.factor_formula[local.factors], n)
            truth = world.values[components.variables[local.variables]]
            rows = counts.rows_of(local.component, truth)
            if np.any(~counts.possible[rows]):
                raise HardConstraintError(
                    "a training database violates a hard formula",
                    hint="check the hard formulas against the training data",
                )
            matrices.append(counts.counts)
            comp_rows.append(counts.component_of_row + base_comp)
            offsets.append(counts.row_offset[:-1] + base_row)
            impossible.append(~counts.possible)
            observed.append(rows + base_row)
            base_row += counts.counts.shape[0]
            base_comp += counts.n_components
        counts_all = vstack(matrices).tocsr() if matrices else csr_matrix((0, len(mln)))
        component_of_row = np.concatenate(comp_rows).astype(np.int64)
        observed_rows = np.concatenate(observed).astype(np.int64)
        n_rows = counts_all.shape[0]
        aggregate = csr_matrix(
            (np.ones(n_rows), (component_of_row, np.arange(n_rows))), shape=(base_comp, n_rows)
        )
        return cls(
            counts=counts_all,
            component_of_row=component_of_row,
            row_offset=np.concatenate((*offsets, [base_row])).astype(np.int64),
            impossible=np.concatenate(impossible),
            observed_rows=observed_rows,
            observed_counts=np.asarray(counts_all[observed_rows].sum(axis=0)).ravel(),
            aggregate=aggregate,
            n_formulas=counts_all.shape[1],
        )

    def _probabilities(
        self, w: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        scores = self.counts @ w
        scores[self.impossible] = -np.inf
        starts = self.row_offset[:-1]
        top = np.maximum.reduceat(scores, starts)
        shifted = np.exp(scores - top[self.component_of_row])
        log_z = top + np.log(np.add.reduceat(shifted, starts))
        return scores, log_z

    def value_and_gradient(self, w: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        scores, log_z = self._probabilities(w)
        p = np.exp(scores - log_z[self.component_of_row])
        value = float(scores[self.observed_rows].sum() - log_z.sum())
        return value, self.observed_counts - self.counts.T @ p

    def hessian_vector(self, w: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        scores, log_z = self._probabilities(w)
        p = np.exp(scores - log_z[self.component_of_row])
        a = self.counts @ v
        mean = self.aggregate @ (p * a)
        return -np.asarray(
            self.counts.T @ (p * (a - mean[self.component_of_row])), dtype=np.float64
        )

    def hessian_diagonal(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        scores, log_z = self._probabilities(w)
        p = np.exp(scores - log_z[self.component_of_row])
        weighted = self.counts.multiply(p[:, None]).tocsr()
        second = np.asarray(self.counts.multiply(self.counts).T @ p).ravel()
        per_component = self.aggregate @ weighted
        first = np.asarray(per_component.multiply(per_component).sum(axis=0)).ravel()
        return np.asarray(first - second, dtype=np.float64)
