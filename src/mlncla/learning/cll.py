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
from mlncla.grounding import Components, GroundNetwork, find_components, ground
from mlncla.inference.subnetwork import select_components
from mlncla.learning.data import hide
from mlncla.learning.objective import Objective
from mlncla.learning.sampled import SampledConditionalLikelihood
from mlncla.learning.world_counts import world_counts
from mlncla.model.evidence import Evidence
from mlncla.model.mln import MLN

__all__ = ["ConditionalLikelihood", "SumObjective", "conditional_likelihood"]


@dataclass(frozen=True, eq=False)
class _Part:
    """Some components of one training world, grounded with the query atoms hidden."""

    world: Evidence
    network: GroundNetwork
    components: Components
    chosen: NDArray[np.int64]


def _split(
    mln: MLN, worlds: Sequence[Evidence], query: Sequence[str], exact_max_atoms: int
) -> tuple[list[_Part], list[_Part]]:
    """Ground each world with the query hidden; its components, small and large."""
    small: list[_Part] = []
    large: list[_Part] = []
    for world in worlds:
        network = ground(mln, hide(world, query))
        components = find_components(network)
        is_small = components.sizes <= exact_max_atoms
        small.append(_Part(world, network, components, np.flatnonzero(is_small)))
        large.append(_Part(world, network, components, np.flatnonzero(~is_small)))
    return small, large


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
        exact_max_atoms: int = 12,
    ) -> ConditionalLikelihood:
        """Enumerate the query worlds of every training world once.

        Raises
        ------
        InferenceError
            A component is larger than ``exact_max_atoms`` (:func:`conditional_likelihood`
            samples those instead).
        HardConstraintError
            A training world violates a hard formula.
        """
        small, large = _split(mln, worlds, query, exact_max_atoms)
        if any(len(part.chosen) for part in large):
            raise InferenceError(
                f"a component of the training data has more than {exact_max_atoms} unknown "
                "query atoms",
                hint="learn_weights samples large components; or raise exact_max_atoms",
            )
        return cls.from_parts(small)

    @classmethod
    def from_parts(cls, parts: Sequence[_Part]) -> ConditionalLikelihood:
        """The exact CLL of the chosen components of each grounded training world."""
        matrices, comp_rows, offsets, impossible, observed = [], [], [], [], []
        base_row = 0
        base_comp = 0
        n_formulas = 0
        for part in parts:
            network, components = part.network, part.components
            n_formulas = n = len(network.mln)
            local = select_components(network, components, part.chosen, np.ones(n))
            counts = world_counts(local, network.factor_formula[local.factors], n)
            truth = part.world.values[components.variables[local.variables]]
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
        counts_all = vstack(matrices).tocsr() if matrices else csr_matrix((0, n_formulas))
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
        """The conditional log-likelihood of the observed worlds at ``w``, and its gradient
        (observed counts minus expected counts)."""
        scores, log_z = self._probabilities(w)
        p = np.exp(scores - log_z[self.component_of_row])
        value = float(scores[self.observed_rows].sum() - log_z.sum())
        return value, self.observed_counts - self._transposed @ p

    def hessian_vector(self, w: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """The Hessian at ``w`` (minus the summed count covariances) times ``v``."""
        scores, log_z = self._probabilities(w)
        p = np.exp(scores - log_z[self.component_of_row])
        a = self.counts @ v
        mean = self.aggregate @ (p * a)
        return -np.asarray(
            self._transposed @ (p * (a - mean[self.component_of_row])), dtype=np.float64
        )

    def hessian_matrix(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        """- sum_c Cov[n_c], dense: sum_rows p n n^T - sum_c m_c m_c^T, m_c the means."""
        scores, log_z = self._probabilities(w)
        p = np.exp(scores - log_z[self.component_of_row])
        weighted = self.counts.multiply(p[:, None]).tocsr()
        means = (self.aggregate @ weighted).tocsr()
        second = (self.counts.T @ weighted).toarray()
        return np.asarray((means.T @ means).toarray() - second, dtype=np.float64)

    def hessian_diagonal(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        """The diagonal of the Hessian at ``w``: minus the variance of each formula's count."""
        # Var(n_i) = sum_rows p n_i^2 - sum_components (sum_{rows of c} p n_i)^2, computed
        # on the nonzeros of the count matrix grouped by (component, formula).
        scores, log_z = self._probabilities(w)
        p = np.exp(scores - log_z[self.component_of_row])
        rows, columns, values, groups, group_column = self._layout
        weighted = p[rows] * values
        second = np.bincount(columns, weighted * values, minlength=self.n_formulas)
        per_group = np.bincount(groups, weighted, minlength=len(group_column))
        first = np.bincount(group_column, per_group * per_group, minlength=self.n_formulas)
        return np.asarray(first - second, dtype=np.float64)

    @property
    def _transposed(self) -> csr_matrix:
        cached = self.__dict__.get("_transposed_cache")
        if cached is None:
            cached = self.__dict__["_transposed_cache"] = self.counts.T.tocsr()
        return cached

    @property
    def _layout(
        self,
    ) -> tuple[
        NDArray[np.int64],
        NDArray[np.int64],
        NDArray[np.float64],
        NDArray[np.int64],
        NDArray[np.int64],
    ]:
        cached = self.__dict__.get("_layout_cache")
        if cached is None:
            coo = self.counts.tocoo()
            rows = coo.row.astype(np.int64)
            columns = coo.col.astype(np.int64)
            keys = self.component_of_row[rows] * self.n_formulas + columns
            unique, groups = np.unique(keys, return_inverse=True)
            cached = (rows, columns, coo.data.astype(np.float64), groups, unique % self.n_formulas)
            self.__dict__["_layout_cache"] = cached
        return cached


@dataclass(frozen=True, eq=False)
class SumObjective:
    """The sum of several objectives (NaN value if any part has none)."""

    parts: tuple[Objective, ...]

    def value_and_gradient(self, w: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        """The summed values and gradients of the parts at ``w``."""
        results = [part.value_and_gradient(w) for part in self.parts]
        return sum(r[0] for r in results), sum(r[1] for r in results)  # type: ignore[return-value]

    def hessian_vector(self, w: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """The summed Hessian-vector products of the parts."""
        return sum(part.hessian_vector(w, v) for part in self.parts)  # type: ignore[return-value]

    def hessian_diagonal(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        """The summed Hessian diagonals of the parts."""
        return sum(part.hessian_diagonal(w) for part in self.parts)  # type: ignore[return-value]

    def hessian_matrix(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        """The summed dense Hessians of the parts."""
        return sum(part.hessian_matrix(w) for part in self.parts)  # type: ignore[return-value]

    def gradient_error(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        """Monte Carlo standard error of the gradient (0 for exact parts)."""
        squares = [
            part.gradient_error(w) ** 2 for part in self.parts if hasattr(part, "gradient_error")
        ]
        return np.sqrt(sum(squares)) if squares else np.zeros_like(w)


def conditional_likelihood(
    mln: MLN,
    worlds: Sequence[Evidence],
    query: Sequence[str],
    *,
    exact_max_atoms: int = 12,
    samples: int = 200,
    seed: int = 0,
) -> Objective:
    """The CLL objective: exact on components of at most ``exact_max_atoms`` query atoms,
    MC-SAT estimates (gradient and Hessian only) on the larger ones."""
    small, large = _split(mln, worlds, query, exact_max_atoms)
    parts: list[Objective] = [ConditionalLikelihood.from_parts(small)]
    for k, part in enumerate(large):
        if not len(part.chosen):
            continue
        n = len(part.network.mln)
        local = select_components(part.network, part.components, part.chosen, np.ones(n))
        truth = part.world.values[part.components.variables[local.variables]].astype(np.int8)
        parts.append(
            SampledConditionalLikelihood.for_training(
                local,
                part.network.factor_formula[local.factors],
                truth,
                n,
                samples=samples,
                seed=seed + 1000 * k,
            )
        )
    return parts[0] if len(parts) == 1 else SumObjective(tuple(parts))
