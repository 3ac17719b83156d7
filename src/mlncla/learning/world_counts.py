"""Formula counts of every world of every small component, as one sparse matrix.

For discriminative learning the worlds to sum over are those of the query atoms given the
evidence. A component of k unknown atoms has 2^k worlds; row ``offset[c] + w`` of the
count matrix ``C`` holds n_i restricted to component c in world w (formula i's true
groundings among c's factors, with their multiplicities). Then, for weights w,

    scores = C @ w,   log Z_c = logsumexp(scores of c's rows),   E[n] = C.T @ p

so every objective and gradient evaluation is two sparse mat-vecs: the enumeration is
done once per database, not once per optimizer iteration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix

from mlncla.inference.subnetwork import LocalNetwork, csr_members

__all__ = ["WorldCounts", "world_counts"]


@dataclass(frozen=True, eq=False)
class WorldCounts:
    """All worlds of a set of components, with their formula counts."""

    counts: csr_matrix  # (total worlds) x formulas
    component_of_row: NDArray[np.int64]
    row_offset: NDArray[np.int64]  # first row of each component; last entry = total
    possible: NDArray[np.bool_]  # False where a hard factor or a block is violated
    position: NDArray[np.int64]  # bit of each local variable within its component's worlds

    @property
    def n_components(self) -> int:
        """The number of components whose worlds are enumerated."""
        return len(self.row_offset) - 1

    def rows_of(self, component: NDArray[np.int64], values: NDArray[np.int8]) -> NDArray[np.int64]:
        """Row of the world given by ``values`` (one per local variable) in each component."""
        world = np.zeros(self.n_components, dtype=np.int64)
        np.add.at(world, component, values.astype(np.int64) << self.position)
        return self.row_offset[:-1] + world


def world_counts(
    local: LocalNetwork, formula_of_factor: NDArray[np.int64], n_formulas: int
) -> WorldCounts:
    """Enumerate every world of every component of ``local`` (keep components small).

    ``local`` must be selected with unit weights, so that its factor weights are the
    factors' multiplicities.
    """
    n_comp = local.n_components
    order = np.argsort(local.component, kind="stable")
    comp_sorted = local.component[order]
    starts = np.searchsorted(comp_sorted, np.arange(n_comp + 1))
    sizes = np.diff(starts)
    rows_per_comp = (1 << sizes).astype(np.int64)
    row_offset = np.concatenate(([0], np.cumsum(rows_per_comp))).astype(np.int64)
    position = np.empty(local.n_variables, dtype=np.int64)
    position[order] = np.arange(local.n_variables) - np.repeat(starts[:-1], sizes)

    row_parts, col_parts, val_parts = [], [], []
    possible = np.ones(int(row_offset[-1]), dtype=bool)
    for k in np.unique(sizes):
        group = np.flatnonzero(sizes == k)
        worlds = np.arange(1 << int(k), dtype=np.int64)
        bits = ((worlds[:, None] >> np.arange(int(k))[None, :]) & 1).astype(bool)
        in_group = np.isin(local.factor_component, group)
        factors = np.flatnonzero(in_group)
        if len(factors):
            clause_ids = csr_members(local.factor_clause_ptr, factors)
            lit_ids = csr_members(local.clause_literal_ptr, clause_ids)
            lit_first = local.clause_literal_ptr[clause_ids]
            lit_last = local.clause_literal_ptr[clause_ids + 1]
            clause_first = local.factor_clause_ptr[factors]
            clause_last = local.factor_clause_ptr[factors + 1]
            clause_starts = np.concatenate(([0], np.cumsum(lit_last - lit_first)[:-1]))
            factor_starts = np.concatenate(([0], np.cumsum(clause_last - clause_first)[:-1]))
            lit_true = (
                bits[:, position[local.literal_variable[lit_ids]]]
                == local.literal_positive[lit_ids]
            )
            clause_true = np.logical_or.reduceat(lit_true, clause_starts.astype(np.int64), axis=1)
            factor_true = np.logical_and.reduceat(
                clause_true, factor_starts.astype(np.int64), axis=1
            )
            comp = local.factor_component[factors]
            hard = local.factor_hard[factors]
            # rows: component offset + world; one entry per (world, factor) that is true
            w_idx, f_idx = np.nonzero(factor_true & ~hard[None, :])
            row_parts.append(row_offset[comp[f_idx]] + w_idx)
            col_parts.append(formula_of_factor[factors[f_idx]])
            val_parts.append(local.factor_weight[factors[f_idx]])
            w_bad, f_bad = np.nonzero(~factor_true & hard[None, :])
            possible[row_offset[comp[f_bad]] + w_bad] = False
        blocks = np.flatnonzero(np.isin(local.block_component, group))
        for b in blocks:
            members = local.block_variables[local.block_ptr[b] : local.block_ptr[b + 1]]
            c = local.block_component[b]
            ok = bits[:, position[members]].sum(axis=1) == 1
            possible[row_offset[c] + np.flatnonzero(~ok)] = False
    rows = np.concatenate(row_parts) if row_parts else np.zeros(0, np.int64)
    cols = np.concatenate(col_parts) if col_parts else np.zeros(0, np.int64)
    vals = np.concatenate(val_parts) if val_parts else np.zeros(0)
    counts = csr_matrix((vals, (rows, cols)), shape=(int(row_offset[-1]), n_formulas))
    counts.sum_duplicates()
    return WorldCounts(
        counts=counts,
        component_of_row=np.repeat(np.arange(n_comp, dtype=np.int64), rows_per_comp),
        row_offset=row_offset,
        possible=possible,
        position=position,
    )
