"""Exact inference by enumeration, vectorized over worlds and over components.

For a component with k unknown atoms, every world w in 0..2^k-1 assigns atom j the bit
(w >> j) & 1. Its log-weight is sum_f w_f [f true in w] (-inf if a hard factor is false or
an exactly-one block is violated); P(x_j) = sum_w exp(score_w) bit_j(w) / Z. All components
of the same size are enumerated together in one set of array operations, chunked over
worlds, with a streaming log-sum-exp.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mlncla.inference.subnetwork import LocalNetwork, csr_members
from mlncla.numeric import unique_integers

__all__ = ["ExactSolution", "solve_exact"]

_CHUNK_CELLS = 1 << 22  # worlds x literals evaluated per array operation


@dataclass(frozen=True, eq=False)
class ExactSolution:
    """Marginals, log partition function and MAP state of local components, by enumeration.

    Arrays are indexed by local variable (``marginals``, ``map_state``) or local component
    (``log_partition``, ``feasible``) of the :class:`LocalNetwork` that was solved.
    """

    marginals: NDArray[np.float64]  # per local variable
    log_partition: NDArray[np.float64]  # per local component (relative to score 0)
    map_state: NDArray[np.int8]  # per local variable: the most probable world
    feasible: NDArray[np.bool_]  # per local component: some world satisfies the hard parts


class _SegmentSum:
    """Sums columns into rows: ``values`` (worlds x items), item i belonging to row
    ``rows[i]``, gives (rows x worlds). (A sparse matrix product without scipy.sparse.)"""

    def __init__(self, rows: NDArray[np.int64], n: int) -> None:
        self.order = np.argsort(rows, kind="stable")
        ordered = rows[self.order]
        self.starts = np.searchsorted(ordered, np.arange(n))
        ends = np.append(self.starts[1:], len(rows))
        self.filled = np.flatnonzero(ends > self.starts)
        self.n = n

    def __call__(self, values: NDArray[np.float64]) -> NDArray[np.float64]:
        out = np.zeros((self.n, values.shape[0]))
        if len(self.filled):
            sums = np.add.reduceat(values[:, self.order], self.starts[self.filled], axis=1)
            out[self.filled] = sums.T
        return out


def _position_in_component(component: NDArray[np.int64]) -> NDArray[np.int64]:
    order = np.argsort(component, kind="stable")
    sorted_comp = component[order]
    starts = np.flatnonzero(np.concatenate(([True], sorted_comp[1:] != sorted_comp[:-1])))
    run = np.arange(len(order)) - np.repeat(starts, np.diff(np.concatenate((starts, [len(order)]))))
    position = np.empty(len(order), dtype=np.int64)
    position[order] = run
    return position


def solve_exact(local: LocalNetwork) -> ExactSolution:
    """Enumerate every world of every component of ``local``."""
    n_var, n_comp = local.n_variables, local.n_components
    sizes = np.bincount(local.component, minlength=n_comp)
    position = _position_in_component(local.component)
    marginals = np.full(n_var, np.nan)
    log_z = np.full(n_comp, -np.inf)
    map_state = np.zeros(n_var, dtype=np.int8)
    feasible = np.zeros(n_comp, dtype=bool)
    for k in unique_integers(sizes):
        group = np.flatnonzero(sizes == k)
        _solve_group(local, group, int(k), position, marginals, log_z, map_state, feasible)
    return ExactSolution(marginals, log_z, map_state, feasible)


def _solve_group(
    local: LocalNetwork,
    group: NDArray[np.int64],
    k: int,
    position: NDArray[np.int64],
    marginals: NDArray[np.float64],
    log_z: NDArray[np.float64],
    map_state: NDArray[np.int8],
    feasible: NDArray[np.bool_],
) -> None:
    n = len(group)
    slot = np.full(local.n_components, -1, dtype=np.int64)
    slot[group] = np.arange(n)
    var_slot = slot[local.component]
    fac_slot = slot[local.factor_component]
    factors = np.flatnonzero(fac_slot >= 0)
    # Literal and clause layout of the group's factors (already contiguous per factor).
    clause_first = local.factor_clause_ptr[factors]
    clause_last = local.factor_clause_ptr[factors + 1]
    clause_ids = csr_members(local.factor_clause_ptr, factors)
    lit_first = local.clause_literal_ptr[clause_ids]
    lit_last = local.clause_literal_ptr[clause_ids + 1]
    lit_ids = csr_members(local.clause_literal_ptr, clause_ids)
    lit_pos = position[local.literal_variable[lit_ids]]
    lit_sign = local.literal_positive[lit_ids]
    clause_starts = np.concatenate(([0], np.cumsum(lit_last - lit_first)[:-1])).astype(np.int64)
    factor_starts = np.concatenate(([0], np.cumsum(clause_last - clause_first)[:-1])).astype(
        np.int64
    )

    soft = ~local.factor_hard[factors]
    rows = fac_slot[factors]
    soft_sum = _SegmentSum(rows[soft], n)
    soft_weight = local.factor_weight[factors][soft]
    hard_sum = _SegmentSum(rows[~soft], n)
    blk_slot = slot[local.block_component]
    blocks = np.flatnonzero(blk_slot >= 0)
    blk_vars = local.block_variables[csr_members(local.block_ptr, blocks)]
    blk_sizes = local.block_ptr[blocks + 1] - local.block_ptr[blocks]
    blk_starts = np.concatenate(([0], np.cumsum(blk_sizes)[:-1])).astype(np.int64)
    blk_pos = position[blk_vars]
    block_sum = _SegmentSum(blk_slot[blocks], n)

    worlds_total = 1 << k
    chunk = max(1, min(worlds_total, _CHUNK_CELLS // max(len(lit_ids), k, 1)))
    running_max = np.full(n, -np.inf)
    total = np.zeros(n)
    bit_total = np.zeros((n, k))
    best_score = np.full(n, -np.inf)
    best_world = np.zeros(n, dtype=np.int64)
    bit_index = np.arange(k, dtype=np.int64)
    for start in range(0, worlds_total, chunk):
        worlds = np.arange(start, min(worlds_total, start + chunk), dtype=np.int64)
        bits = ((worlds[:, None] >> bit_index[None, :]) & 1).astype(bool)  # (W, k)
        scores = np.zeros((n, len(worlds)))
        if len(factors):
            lit_true = bits[:, lit_pos] == lit_sign[None, :]
            clause_true = np.logical_or.reduceat(lit_true, clause_starts, axis=1)
            factor_true = np.logical_and.reduceat(clause_true, factor_starts, axis=1)
            scores += soft_sum(factor_true[:, soft] * soft_weight)
            violated = hard_sum((~factor_true[:, ~soft]).astype(np.float64))
            scores[violated > 0] = -np.inf
        if len(blocks):
            counts = np.add.reduceat(bits[:, blk_pos].astype(np.int64), blk_starts, axis=1)
            bad = block_sum((counts != 1).astype(np.float64))
            scores[bad > 0] = -np.inf
        chunk_max = scores.max(axis=1)
        new_max = np.maximum(running_max, chunk_max)
        finite = np.isfinite(new_max)
        # (subtracted only where the maximum is finite: -inf - -inf, a component with no
        # feasible world so far, is not computed)
        gap = np.subtract(running_max, new_max, out=np.zeros(n), where=finite)
        scale_old = np.where(finite, np.exp(gap), 0.0)
        shifted = np.where(
            finite[:, None], scores - np.where(finite, new_max, 0.0)[:, None], -np.inf
        )
        weights = np.exp(shifted)
        total = total * scale_old + weights.sum(axis=1)
        bit_total = bit_total * scale_old[:, None] + weights @ bits.astype(np.float64)
        running_max = new_max
        arg = scores.argmax(axis=1)
        better = chunk_max > best_score
        best_score = np.where(better, chunk_max, best_score)
        best_world = np.where(better, worlds[arg], best_world)

    ok = np.isfinite(running_max)
    feasible[group] = ok
    log_z[group] = np.where(ok, running_max + np.log(np.where(ok, total, 1.0)), -np.inf)
    members = np.flatnonzero(var_slot >= 0)
    s = var_slot[members]
    p = position[members]
    with np.errstate(invalid="ignore", divide="ignore"):
        # (a sum of the world weights of a subset can round above the total by an ulp)
        ratio = np.minimum(bit_total[s, p] / np.where(ok[s], total[s], 1.0), 1.0)
        marginals[members] = np.where(ok[s], ratio, np.nan)
    map_state[members] = ((best_world[s] >> p) & 1).astype(np.int8)
