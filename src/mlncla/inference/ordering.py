"""Elimination orders: greedy min-fill, and the clique tree the order induces.

Eliminating a variable v multiplies every table that mentions v into one table over v and
its current neighbours (its *cluster*), sums v out, and connects the neighbours (the
*fill-in* edges). Greedy min-fill picks, at each step, the variable adding the fewest
fill-in edges, ties broken by the size of its cluster's table (Kjaerulff 1990; Koller &
Friedman 2009, sec. 9.4.3). The largest cluster has treewidth + 1 variables at best; its
table, the product of its variables' numbers of values, is what elimination must hold.

The greedy search stops as soon as every remaining variable's cluster would exceed the
budget: a component that cannot be eliminated costs no more than the proof that it
cannot (no variable whose table is over the budget is ever scored). Neither greedy rule
is best everywhere: on a 20 x 14 grid min-fill finds treewidth 20, min-weight 22, and a
breadth-first sweep 15, but the sweep is worse on chains and trees; :func:`best_plan`
tries all three when min-fill's tables are large.
"""

from __future__ import annotations

import heapq
import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["EliminationPlan", "best_plan", "plan_elimination"]

# Below this many entries in its largest table an order is cheap enough as it is.
_GOOD_ENOUGH = 1 << 10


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


def _sweep(adjacency: list[set[int]]) -> list[int]:
    """Breadth-first ranks from a pseudo-peripheral variable (the last one reached by a
    breadth-first search from the last one reached from variable 0): eliminating in this
    order sweeps a band across the graph, whose width bounds the clusters (a w x L grid
    gets about w, where the greedy rules reach 1.5 w)."""
    n = len(adjacency)
    rank = [0] * n
    start = 0
    for _ in range(2):
        seen = [False] * n
        seen[start] = True
        queue = deque([start])
        position = 0
        while queue:
            v = queue.popleft()
            rank[v] = position
            position += 1
            for u in sorted(adjacency[v]):
                if not seen[u]:
                    seen[u] = True
                    queue.append(u)
        start = v
    return rank


def plan_elimination(
    dims: Sequence[int],
    scopes: Sequence[tuple[int, ...]],
    max_table: int,
    *,
    heuristic: str = "fill",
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
    heuristic
        ``"fill"``: fewest fill-in edges first, ties by table size (min-fill);
        ``"size"``: smallest table first, ties by fill-in (min-weight);
        ``"sweep"``: breadth-first from a far variable (a band through the graph).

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
    by_fill = heuristic == "fill"
    rank = _sweep(adjacency) if heuristic == "sweep" else None
    version = [0] * n
    heap: list[tuple[float, float, int, int]] = []

    def push(v: int) -> None:
        version[v] += 1
        size = _table(dims, v, adjacency[v], cap)
        # over the budget now, but a later step may shrink it: kept last, never scored
        fill = _fill(v, adjacency) if size <= cap else math.inf
        if rank is not None:
            first, second = float(rank[v]), 0.0
        elif by_fill:
            first, second = fill, size
        else:
            first, second = (size if size <= cap else math.inf), fill
        heapq.heappush(heap, (first, second, v, version[v]))

    for v in range(n):
        push(v)
    order: list[int] = []
    clusters: list[tuple[int, ...]] = []
    inputs: list[tuple[int, ...]] = []
    parent: list[int] = []
    largest = total = 0
    eliminated = [False] * n
    while len(order) < n:
        _, _, v, seen = heapq.heappop(heap)
        if seen != version[v] or eliminated[v]:
            continue
        size = _table(dims, v, adjacency[v], cap)
        if size > cap:
            # greedy: every variable left is over the budget, report the least of their
            # tables; a fixed order: the table of the step it cannot take
            left = [v] if rank is not None else [u for u in range(n) if not eliminated[u]]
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


def best_plan(
    dims: Sequence[int], scopes: Sequence[tuple[int, ...]], max_table: int
) -> EliminationPlan:
    """The best of the min-fill, min-weight and sweep plans (smallest largest table, then
    smallest total); the other two are only tried when min-fill's largest table is large
    or over the budget.

    >>> best_plan([2, 2, 2], [(0, 1), (1, 2)], max_table=16).largest_table
    4
    """
    plan = plan_elimination(dims, scopes, max_table)
    if plan.fits and plan.largest_table <= _GOOD_ENOUGH:
        return plan
    plans = [plan] + [
        plan_elimination(dims, scopes, max_table, heuristic=h) for h in ("size", "sweep")
    ]
    fitting = [p for p in plans if p.fits]
    if fitting:
        return min(fitting, key=lambda p: (p.largest_table, p.total_table))
    return min(plans, key=lambda p: p.needed)
