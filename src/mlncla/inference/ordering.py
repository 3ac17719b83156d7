"""Elimination orders: greedy min-fill, and the clique tree the order induces.

Eliminating a variable v multiplies every table that mentions v into one table over v and
its current neighbours (its *cluster*), sums v out, and connects the neighbours (the
*fill-in* edges). Greedy min-fill picks, at each step, the variable adding the fewest
fill-in edges, ties broken by the size of its cluster's table (Kjaerulff 1990; Koller &
Friedman 2009, sec. 9.4.3). The largest cluster has treewidth + 1 variables at best; its
table, the product of its variables' numbers of values, is what elimination must hold.

The greedy search stops as soon as every remaining variable's cluster would exceed the
budget: a component that cannot be eliminated costs no more than the proof that it
cannot (no variable whose table is over the budget is ever scored).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["EliminationPlan", "plan_elimination"]


@dataclass(frozen=True)
class EliminationPlan:
    """A min-fill order and its clique tree, or why there is none within the budget.

    Step ``i`` eliminates ``order[i]``: it combines the tables ``inputs[i]`` (ids below
    ``n_tables`` are the given tables, ``n_tables + j`` the message of step ``j``) into
    one over ``clusters[i]`` (sorted, including ``order[i]``) and sends a message over
    ``clusters[i]`` without ``order[i]`` to step ``parent[i]`` (-1: a root, whose message
    is a number). If ``fits`` is False the steps are empty and ``needed`` is the smallest
    table the next step would have had to build.
    """

    fits: bool
    needed: int
    n_tables: int
    order: tuple[int, ...] = ()
    clusters: tuple[tuple[int, ...], ...] = ()
    inputs: tuple[tuple[int, ...], ...] = ()
    parent: tuple[int, ...] = ()
    largest_table: int = 0
    total_table: int = 0

    @property
    def treewidth(self) -> int:
        """Variables in the largest cluster, minus one (-1 for no variables)."""
        return max((len(c) for c in self.clusters), default=0) - 1


def _table(dims: Sequence[int], v: int, neighbours: set[int], cap: int) -> int:
    """Entries of v's cluster table, or ``cap + 1`` as soon as it exceeds ``cap``."""
    size = dims[v]
    for u in neighbours:
        size *= dims[u]
        if size > cap:
            return cap + 1
    return size


def _fill(v: int, adjacency: list[set[int]]) -> int:
    neighbours = adjacency[v]
    missing = sum(len(neighbours - adjacency[u]) - 1 for u in neighbours)
    return missing // 2


def plan_elimination(
    dims: Sequence[int],
    scopes: Sequence[tuple[int, ...]],
    max_table: int,
) -> EliminationPlan:
    """A greedy min-fill order over variables ``0..len(dims)-1`` with ``dims[v]`` values
    and tables over ``scopes``, and its clique tree.

    Parameters
    ----------
    dims
        Values of each variable (2 for an atom, k for an exactly-one block of k atoms).
    scopes
        The variables of each table, sorted.
    max_table
        The largest table (entries) a step may build; above it the plan does not fit.

    Examples
    --------
    A chain a - b - c of atoms: eliminated from an end, no table exceeds 4 entries.

    >>> plan = plan_elimination([2, 2, 2], [(0, 1), (1, 2)], max_table=16)
    >>> plan.fits, plan.largest_table, plan.treewidth
    (True, 4, 1)
    >>> plan_elimination([2, 2, 2], [(0, 1, 2)], max_table=4).needed
    8
    """
    n, n_tables = len(dims), len(scopes)
    adjacency: list[set[int]] = [set() for _ in range(n)]
    pending: list[set[int]] = [set() for _ in range(n)]
    item_scope: list[tuple[int, ...]] = list(scopes)
    for t, scope in enumerate(scopes):
        for v in scope:
            adjacency[v].update(scope)
            pending[v].add(t)
    for v in range(n):
        adjacency[v].discard(v)
    cap = max_table
    version = [0] * n
    heap: list[tuple[float, int, int, int]] = []

    def push(v: int) -> None:
        version[v] += 1
        size = _table(dims, v, adjacency[v], cap)
        # over the budget now, but a later step may shrink it: kept last, never scored
        fill = _fill(v, adjacency) if size <= cap else math.inf
        heapq.heappush(heap, (fill, size, v, version[v]))

    for v in range(n):
        push(v)
    order: list[int] = []
    clusters: list[tuple[int, ...]] = []
    inputs: list[tuple[int, ...]] = []
    parent: list[int] = []
    largest = total = 0
    eliminated = [False] * n
    while len(order) < n:
        _, size, v, seen = heapq.heappop(heap)
        if seen != version[v] or eliminated[v]:
            continue
        if size > cap:
            # every variable left is over the budget: report the least of their tables
            left = (u for u in range(n) if not eliminated[u])
            needed = min(_table(dims, u, adjacency[u], 1 << 62) for u in left)
            return EliminationPlan(fits=False, needed=needed, n_tables=n_tables)
        step = len(order)
        neighbours = adjacency[v]
        consumed = tuple(sorted(pending[v]))
        for item in consumed:
            for u in item_scope[item]:
                if u != v:
                    pending[u].discard(item)
            if item >= n_tables:
                parent[item - n_tables] = step
        message = tuple(sorted(neighbours))
        item_scope.append(message)
        for u in message:
            pending[u].add(n_tables + step)
        order.append(v)
        clusters.append(tuple(sorted((v, *neighbours))))
        inputs.append(consumed)
        parent.append(-1)
        largest, total = max(largest, size), total + size
        eliminated[v] = True
        # New edges among v's neighbours change the fill of their common neighbours;
        # the neighbours themselves lose v (and maybe gain edges).
        touched = set(neighbours)
        for u in neighbours:
            adjacency[u].discard(v)
            new = neighbours - adjacency[u] - {u}
            if new:
                for x in new:
                    touched.update(adjacency[u] & adjacency[x])
                adjacency[u] |= new
        adjacency[v] = set()
        for u in touched:
            if not eliminated[u]:
                push(u)
    return EliminationPlan(
        fits=True,
        needed=largest,
        n_tables=n_tables,
        order=tuple(order),
        clusters=tuple(clusters),
        inputs=tuple(inputs),
        parent=tuple(parent),
        largest_table=largest,
        total_table=total,
    )
