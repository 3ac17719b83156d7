"""Exact inference by variable elimination on a calibrated clique tree (log space).

With tables phi_f over variables (atoms, and exactly-one blocks as one variable of k
values: :mod:`mlncla.inference.factors`), P(x) = exp(sum_f phi_f(x)) / Z. Eliminating the
variables in a min-fill order (:mod:`mlncla.inference.ordering`), step i sums the tables
and messages that mention v_i into its cluster potential psi_i over C_i and sends

    m_i(S_i) = log sum_{v_i} exp psi_i(C_i),   S_i = C_i \\ {v_i}

to the step that eliminates S_i's next variable; log Z is the sum of the root messages
(Zhang & Poole 1994). A second pass, from the roots down, calibrates every cluster
(Hugin's scheme, Jensen et al. 1990; Koller & Friedman 2009, sec. 10.3):

    beta_i = psi_i + delta_i,   delta_c = log sum_{C_i \\ S_c} exp beta_i - m_c

for each child c of i (with delta_c = -inf where m_c = -inf: 0/0 = 0), so that
beta_i is log Z plus the log-marginal of C_i and P(v_i = x) comes from beta_i alone. For
the MAP state the first pass maximises instead of summing and the second assigns each
variable its best value given the variables eliminated after it (max-product).

Components with the same structure (the same variables' sizes and tables' scopes, as the
22 objects of the affordance data) share one order and run as one batch of arrays.
:func:`mlncla.inference.exact.solve_exact` (enumeration) is the naive twin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mlncla.inference.factors import FactorTables, factor_tables
from mlncla.inference.ordering import EliminationPlan, best_plan
from mlncla.inference.subnetwork import LocalNetwork

__all__ = ["TOTAL_TABLES", "EliminationSolution", "solve_elimination"]

# The tables a component keeps between the two passes may total this many times the
# largest-table budget (a long chain of large clusters fits each step but not memory).
TOTAL_TABLES = 8


@dataclass(frozen=True, eq=False)
class EliminationSolution:
    """Per local component: ``solved`` (within the budget), and if so its log partition
    function (with ``map_state``: the MAP state's log-score instead), feasibility, largest
    cluster table and treewidth; per local variable the marginal, or the MAP value. Where
    not solved, ``largest_table`` is the smallest table elimination would have needed
    (``total_table`` all of them together), the marginals are NaN and ``feasible`` is
    True."""

    solved: NDArray[np.bool_]
    marginals: NDArray[np.float64]
    log_partition: NDArray[np.float64]
    map_state: NDArray[np.int8]
    feasible: NDArray[np.bool_]
    largest_table: NDArray[np.int64]
    total_table: NDArray[np.int64]
    treewidth: NDArray[np.int64]


_SMALL = 1 << 12  # below this many entries, log-add-exp reductions beat exp-sum-log


def _lse(a: NDArray[np.float64], axes: tuple[int, ...]) -> NDArray[np.float64]:
    """log sum exp over ``axes`` (-inf where every term is -inf)."""
    if not axes:
        return a
    if len(axes) == 1 and a.size <= _SMALL:
        return np.logaddexp.reduce(a, axis=axes[0])  # type: ignore[no-any-return]
    if a.size <= _SMALL:
        # one ufunc reduction per axis: no shift, no temporaries (the clusters of chains
        # and trees are a few entries each, and there are thousands of them)
        for axis in sorted(axes, reverse=True):
            a = np.logaddexp.reduce(a, axis=axis)
        return a
    top = a.max(axis=axes, keepdims=True)
    top = np.where(np.isfinite(top), top, 0.0)
    with np.errstate(divide="ignore"):
        out: NDArray[np.float64] = np.log(np.exp(a - top).sum(axis=axes)) + np.squeeze(top, axes)
    return out


class _Batch:
    """The tables of one batch of same-structure components, and the plan's bookkeeping."""

    def __init__(
        self, plan: EliminationPlan, dims: tuple[int, ...], tables: list[NDArray[np.float64]]
    ) -> None:
        self.plan, self.dims, self.tables = plan, dims, tables
        self.separators = [
            tuple(u for u in c if u != v) for c, v in zip(plan.clusters, plan.order, strict=True)
        ]

    def expand(
        self, table: NDArray[np.float64], scope: tuple[int, ...], cluster: tuple[int, ...]
    ) -> NDArray[np.float64]:
        """``table`` over ``scope`` (a subset of ``cluster``) shaped to broadcast over it."""
        if len(scope) == len(cluster):
            return table
        shape = [table.shape[0]] + [self.dims[u] if u in scope else 1 for u in cluster]
        return table.reshape(shape)

    def potential(
        self,
        step: int,
        scopes: list[tuple[int, ...]],
        messages: list[NDArray[np.float64]],
        batch: int,
    ) -> NDArray[np.float64]:
        cluster = self.plan.clusters[step]
        n_tables = self.plan.n_tables
        psi: NDArray[np.float64] | None = None
        # the inputs' scopes together are the cluster: their broadcast sum has its shape
        for item in self.plan.inputs[step]:
            if item < n_tables:
                term = self.expand(self.tables[item], scopes[item], cluster)
            else:
                j = item - n_tables
                term = self.expand(messages[j], self.separators[j], cluster)
            psi = term if psi is None else psi + term
        if psi is None:  # a variable in no table
            return np.zeros((batch, *(self.dims[u] for u in cluster)))
        return psi


def _sum_product(
    plan: EliminationPlan,
    dims: tuple[int, ...],
    scopes: list[tuple[int, ...]],
    tables: list[NDArray[np.float64]],
    batch: int,
    certain: bool,
) -> tuple[NDArray[np.float64], list[NDArray[np.float64]]]:
    """log Z (per component of the batch) and, per step, the unnormalised log-marginal of
    its variable (``certain``: some table holds -inf, a hard factor or a ruled-out value)."""
    tree = _Batch(plan, dims, tables)
    psi: list[NDArray[np.float64] | None] = []
    messages: list[NDArray[np.float64]] = []
    for step, v in enumerate(plan.order):
        potential = tree.potential(step, scopes, messages, batch)
        psi.append(potential)
        messages.append(_lse(potential, (1 + plan.clusters[step].index(v),)))
    log_z = np.zeros(batch)
    for step, p in enumerate(plan.parent):
        if p < 0:
            log_z = log_z + messages[step]
    children: list[list[int]] = [[] for _ in plan.order]
    for step, p in enumerate(plan.parent):
        if p >= 0:
            children[p].append(step)
    delta: list[NDArray[np.float64] | None] = [None] * len(plan.order)
    marginals: list[NDArray[np.float64]] = [np.zeros(0)] * len(plan.order)
    for step in range(len(plan.order) - 1, -1, -1):
        cluster = plan.clusters[step]
        down, own = delta[step], psi[step]
        assert own is not None
        belief = own if down is None else own + tree.expand(down, tree.separators[step], cluster)
        psi[step] = None  # (no longer needed: free it as we go)
        axis = cluster.index(plan.order[step])
        marginals[step] = _lse(belief, tuple(1 + a for a in range(len(cluster)) if a != axis))
        for child in children[step]:
            separator = tree.separators[child]
            summed = _lse(belief, tuple(1 + a for a, u in enumerate(cluster) if u not in separator))
            # Hugin's 0/0 = 0: where the child's message is -inf, so is ``summed``
            message = messages[child]
            delta[child] = summed - (_finite(message) if certain else message)
    return log_z, marginals


def _finite(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """``a`` with -inf as 0 (subtracting it then leaves -inf entries -inf, without NaN)."""
    return np.where(np.isneginf(a), 0.0, a)


def _max_product(
    plan: EliminationPlan,
    dims: tuple[int, ...],
    scopes: list[tuple[int, ...]],
    tables: list[NDArray[np.float64]],
    batch: int,
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The best score (per component of the batch) and a state attaining it."""
    tree = _Batch(plan, dims, tables)
    messages: list[NDArray[np.float64]] = []
    best: list[NDArray[np.int64]] = []
    for step, v in enumerate(plan.order):
        potential = tree.potential(step, scopes, messages, batch)
        axis = 1 + plan.clusters[step].index(v)
        messages.append(potential.max(axis=axis))
        best.append(potential.argmax(axis=axis))
    score = np.zeros(batch)
    for step, p in enumerate(plan.parent):
        if p < 0:
            score = score + messages[step]
    state = np.zeros((batch, len(dims)), dtype=np.int64)
    rows = np.arange(batch)
    for step in range(len(plan.order) - 1, -1, -1):
        index = (rows, *(state[:, u] for u in tree.separators[step]))
        state[:, plan.order[step]] = best[step][index]
    return score, state


def solve_elimination(
    local: LocalNetwork, max_table: int, *, map_state: bool = False
) -> EliminationSolution:
    """Eliminate every component of ``local`` whose tables fit ``max_table`` entries.

    Parameters
    ----------
    local
        The components (:func:`~mlncla.inference.subnetwork.select_components`).
    max_table
        The largest table, in entries, a component may need; larger ones are left unsolved
        (and the tables of one component may total ``TOTAL_TABLES`` times this).
    map_state
        Compute the MAP state by max-product (instead of the marginals).

    Returns
    -------
    EliminationSolution
        Marginals (or the MAP state), log Z and feasibility of the solved components.
    """
    tables = factor_tables(local, max_table)
    n_comp, n_var = local.n_components, local.n_variables
    solved = np.zeros(n_comp, dtype=bool)
    log_z = np.full(n_comp, np.nan)
    largest = np.minimum(tables.factor_table, 2.0**62).astype(np.int64)
    total = largest.copy()
    treewidth = np.full(n_comp, -1, dtype=np.int64)
    var_ptr = np.concatenate(([0], np.cumsum(tables.variable_size))).astype(np.int64)
    # per (variable, value): log-marginal (normalised at the end) or MAP state 0/1
    flat = np.full(int(var_ptr[-1]), np.nan)
    table_start = np.searchsorted(tables.table_component, np.arange(n_comp + 1))
    for comps, plan, dims, rel_scopes in _batches(tables, table_start, max_table):
        largest[comps], total[comps] = plan.needed, plan.total_table
        if not plan.fits or plan.total_table > TOTAL_TABLES * max_table:
            continue
        solved[comps], treewidth[comps] = True, plan.treewidth
        step = max(1, (TOTAL_TABLES * max_table) // max(plan.total_table, 1))
        for first in range(0, len(comps), step):
            part = comps[first : first + step]
            batch, certain = _gather(tables, table_start, part, rel_scopes, dims)
            starts = tables.component_start[part]
            if map_state:
                score, state = _max_product(plan, dims, rel_scopes, batch, len(part))
                log_z[part] = score
                for r, d in enumerate(dims):
                    cells = var_ptr[starts + r][:, None] + np.arange(d)
                    flat[cells] = state[:, r][:, None] == np.arange(d)
            else:
                log_z[part], marginals = _sum_product(
                    plan, dims, rel_scopes, batch, len(part), certain
                )
                for s, v in enumerate(plan.order):
                    cells = var_ptr[starts + v][:, None] + np.arange(dims[v])
                    flat[cells] = marginals[s]
    if not map_state:
        flat = _normalise(flat, var_ptr)
    on_local = flat[var_ptr[tables.of_local] + tables.value_of_local]
    feasible = ~solved | np.isfinite(log_z)
    marginals_out = np.where(feasible[local.component], on_local, np.nan)
    return EliminationSolution(
        solved=solved,
        marginals=marginals_out if not map_state else np.full(n_var, np.nan),
        log_partition=log_z,
        map_state=(on_local == 1).astype(np.int8) if map_state else np.zeros(n_var, np.int8),
        feasible=feasible,
        largest_table=largest,
        total_table=total,
        treewidth=treewidth,
    )


def _batches(
    tables: FactorTables, table_start: NDArray[np.int64], max_table: int
) -> list[tuple[NDArray[np.int64], EliminationPlan, tuple[int, ...], list[tuple[int, ...]]]]:
    """Components grouped by structure, each group with its plan."""
    groups: dict[tuple[tuple[int, ...], tuple[tuple[int, ...], ...]], list[int]] = {}
    start = tables.component_start.tolist()
    sizes = tables.variable_size.tolist()
    for c in np.flatnonzero(~tables.oversized).tolist():
        s0 = start[c]
        dims = tuple(sizes[s0 : start[c + 1]])
        own = range(table_start[c], table_start[c + 1])
        rel = tuple(tuple(v - s0 for v in tables.scopes[t]) for t in own)
        groups.setdefault((dims, rel), []).append(c)
    out = []
    for (dims, rel), comps in groups.items():
        plan = best_plan(dims, rel, max_table)
        out.append((np.array(comps, dtype=np.int64), plan, dims, list(rel)))
    return out


def _normalise(log_p: NDArray[np.float64], ptr: NDArray[np.int64]) -> NDArray[np.float64]:
    """Probabilities from unnormalised log-probabilities, segment by segment (NaN where a
    segment is all -inf or unsolved)."""
    if len(log_p) == 0:
        return log_p
    starts = ptr[:-1]
    top = np.maximum.reduceat(np.nan_to_num(log_p, nan=-np.inf), starts)
    top = np.where(np.isfinite(top), top, 0.0)
    p = np.exp(log_p - np.repeat(top, np.diff(ptr)))
    total = np.repeat(np.add.reduceat(p, starts), np.diff(ptr))
    out: NDArray[np.float64] = np.full(len(p), np.nan)
    np.divide(p, total, out=out, where=total > 0)
    # (a sum of weights of a subset can round above the total by an ulp)
    return np.minimum(out, 1.0)


def _gather(
    tables: FactorTables,
    table_start: NDArray[np.int64],
    comps: NDArray[np.int64],
    scopes: list[tuple[int, ...]],
    dims: tuple[int, ...],
) -> tuple[list[NDArray[np.float64]], bool]:
    """The tables of same-structure components ``comps``, each with a leading batch axis,
    and whether any entry is -inf."""
    # same structure: each component's tables are one run of values of the same layout
    first = tables.table_ptr[table_start[comps]]
    offsets = tables.table_ptr[table_start[comps[0]] : table_start[comps[0] + 1] + 1] - first[0]
    block = tables.values[first[:, None] + np.arange(int(offsets[-1]))]
    bounds = offsets.tolist()
    shaped = [
        block[:, bounds[j] : bounds[j + 1]].reshape((len(comps), *(dims[u] for u in scope)))
        for j, scope in enumerate(scopes)
    ]
    return shaped, bool(np.isneginf(block).any())
