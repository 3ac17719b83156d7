"""Log-space tables of a local network, over variables of k values (for elimination).

Each unknown atom outside exactly-one blocks is a variable of 2 values; each open block of
k unknown atoms is *one* variable of k values (its j-th atom is true iff the variable takes
value j), so the block's constraint is in the variables themselves and no table ever holds
a world that breaks it. Ground factor f (a conjunction of clauses) over variables
x_1..x_m becomes the table

    phi_f(x_1..x_m) = w_f [f true]      (soft)
    phi_f(x_1..x_m) = 0 or -inf          (hard: true or false)

in C order over its scope; tables over the same scope are summed (one table per scope).
Truth tables are built by broadcasting, for all factors of the same shape at once (see
:func:`_truth`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mlncla.inference.subnetwork import LocalNetwork, csr_members

__all__ = ["FactorTables", "factor_tables"]

_CHUNK_CELLS = 1 << 20  # table entries of same-shape factors evaluated per array operation


@dataclass(frozen=True, eq=False)
class FactorTables:
    """A local network as elimination variables and one log-space table per scope.

    Elimination variables are numbered by component, then by their first local variable,
    so each component's are ``component_start[c]:component_start[c + 1]``. Components with
    ``oversized`` set have a ground factor whose table alone exceeds the budget; their
    tables are not built.
    """

    variable_size: NDArray[np.int64]  # values of each elimination variable
    component_start: NDArray[np.int64]  # CSR local component -> its elimination variables
    of_local: NDArray[np.int64]  # per local variable: its elimination variable
    value_of_local: NDArray[np.int64]  # per local variable: the value at which it is true
    scopes: list[tuple[int, ...]]  # per table, sorted elimination variables
    table_ptr: NDArray[np.int64]  # CSR table -> values
    values: NDArray[np.float64]  # log-space tables, each in C order over its scope
    table_component: NDArray[np.int64]
    oversized: NDArray[np.bool_]  # per local component
    factor_table: NDArray[np.float64]  # per local component: its largest factor's table


def _variables(local: LocalNetwork) -> tuple[NDArray[np.int64], ...]:
    n_var = local.n_variables
    block_of = np.full(n_var, -1, dtype=np.int64)
    block_sizes = np.diff(local.block_ptr)
    block_of[local.block_variables] = np.repeat(np.arange(local.n_blocks), block_sizes)
    free = np.flatnonzero(block_of < 0)
    first_member = np.full(local.n_blocks, n_var, dtype=np.int64)
    np.minimum.at(first_member, block_of[local.block_variables], local.block_variables)
    unit_key = np.concatenate((free, first_member))
    unit_component = np.concatenate((local.component[free], local.block_component))
    unit_size = np.concatenate((np.full(len(free), 2, dtype=np.int64), block_sizes))
    order = np.lexsort((unit_key, unit_component))
    rank = np.empty(len(order), dtype=np.int64)
    rank[order] = np.arange(len(order))
    of_local = np.empty(n_var, dtype=np.int64)
    of_local[free] = rank[: len(free)]
    of_local[local.block_variables] = rank[len(free) + block_of[local.block_variables]]
    value_of_local = np.ones(n_var, dtype=np.int64)
    value_of_local[local.block_variables] = np.arange(len(local.block_variables)) - np.repeat(
        local.block_ptr[:-1], block_sizes
    )
    start = np.searchsorted(unit_component[order], np.arange(local.n_components + 1))
    return unit_size[order], start.astype(np.int64), of_local, value_of_local


def _ptr(counts: NDArray[np.int64]) -> NDArray[np.int64]:
    return np.concatenate(([0], np.cumsum(counts))).astype(np.int64)


def _row_groups(rows: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The distinct rows of an integer matrix, sorted, and each row's index among them.

    Rows are coded as one mixed-radix integer when that fits in 62 bits (a sort of
    integers, much faster than ``np.unique(axis=0)``, which sorts byte strings).
    """
    n, width = rows.shape
    if n == 0 or width == 0:
        return rows[:1], np.zeros(n, dtype=np.int64)
    low = rows.min(axis=0)
    span = (rows.max(axis=0) - low + 1).tolist()
    if sum(int(s).bit_length() for s in span) > 62:
        unique, inverse = np.unique(rows, axis=0, return_inverse=True)
        return unique, inverse.reshape(-1).astype(np.int64)
    code = np.zeros(n, dtype=np.int64)
    for column, radix in enumerate(span):
        code = code * radix + (rows[:, column] - low[column])
    _, first, inverse = np.unique(code, return_index=True, return_inverse=True)
    return rows[first], inverse.reshape(-1).astype(np.int64)


def factor_tables(local: LocalNetwork, max_table: int) -> FactorTables:
    """The tables of every component of ``local`` whose factors each fit ``max_table``."""
    size, start, of_local, value_of_local = _variables(local)
    n_fac, n_evar = local.n_factors, max(len(size), 1)
    clause_factor = np.repeat(np.arange(n_fac), np.diff(local.factor_clause_ptr))
    literal_clause = np.repeat(np.arange(len(clause_factor)), np.diff(local.clause_literal_ptr))
    literal_factor = clause_factor[literal_clause]
    # scope entries: the distinct (factor, variable) pairs, sorted
    unique, inverse = np.unique(
        literal_factor * n_evar + of_local[local.literal_variable], return_inverse=True
    )
    scope_factor, scope_var = unique // n_evar, unique % n_evar
    scope_ptr = _ptr(np.bincount(scope_factor, minlength=n_fac))
    width = int(np.diff(scope_ptr).max()) if n_fac else 0
    scope_rows = np.full((n_fac, width), -1, dtype=np.int64)
    scope_rows[scope_factor, np.arange(len(scope_var)) - scope_ptr[scope_factor]] = scope_var
    dim_rows = np.where(scope_rows >= 0, size[np.maximum(scope_rows, 0)], 0)
    # (in floats: the table of a factor over many blocks may not fit in an integer)
    table = np.where(dim_rows > 0, dim_rows, 1).astype(np.float64).prod(axis=1)
    factor_table = np.zeros(local.n_components)
    np.maximum.at(factor_table, local.factor_component, table)
    oversized = factor_table > max_table
    kept = np.flatnonzero(~oversized[local.factor_component])
    kept_size = table[kept].astype(np.int64)
    entry_of_literal = inverse.reshape(-1) - scope_ptr[literal_factor]
    sat = _truth(local, kept, kept_size, dim_rows, entry_of_literal, value_of_local)
    # One table per distinct scope: identical scopes (unit clauses of several formulas,
    # both directions of an implication) are summed. Scope rows are padded with -1, so
    # the sorted distinct rows run component by component.
    rows, group = _row_groups(scope_rows[kept])
    scopes = [tuple(v for v in row if v >= 0) for row in rows.tolist()] if len(kept) else []
    group_size = np.where(rows >= 0, size[np.maximum(rows, 0)], 1).prod(axis=1)
    table_ptr = _ptr(group_size.astype(np.int64)[: len(scopes)])
    target = np.repeat(table_ptr[:-1][group] - _ptr(kept_size)[:-1], kept_size)
    target += np.arange(len(target))
    weight = np.repeat(local.factor_weight[kept], kept_size)
    hard = np.repeat(local.factor_hard[kept], kept_size)
    cell = np.where(hard, np.where(sat, 0.0, -np.inf), np.where(sat, weight, 0.0))
    values = np.bincount(target, weights=cell, minlength=int(table_ptr[-1]))
    table_component = np.searchsorted(start, [s[0] for s in scopes], side="right") - 1
    return FactorTables(
        variable_size=size,
        component_start=start,
        of_local=of_local,
        value_of_local=value_of_local,
        scopes=scopes,
        table_ptr=table_ptr,
        values=values.astype(np.float64),
        table_component=np.asarray(table_component, dtype=np.int64),
        oversized=oversized,
        factor_table=factor_table,
    )


def _truth(
    local: LocalNetwork,
    factors: NDArray[np.int64],
    table: NDArray[np.int64],
    dim_rows: NDArray[np.int64],
    entry_of_literal: NDArray[np.int64],
    value_of_local: NDArray[np.int64],
) -> NDArray[np.bool_]:
    """Truth of each of ``factors`` at each assignment of its table, concatenated.

    A clause is false where every literal is, and the values of one variable that make
    all of its literals in the clause false form a vector ("false vector"): no positive
    literal names the value, and every negative one does. The clause's false table is
    the outer AND of its variables' false vectors; a factor is true where none of its
    clauses' tables is. Factors with the same number of clauses and the same table shape
    are evaluated together, by broadcasting.
    """
    clause_ptr, literal_ptr = local.factor_clause_ptr, local.clause_literal_ptr
    n_clauses = clause_ptr[factors + 1] - clause_ptr[factors]
    clauses = csr_members(clause_ptr, factors)
    width = (dim_rows[factors] > 0).sum(axis=1)
    clause_owner = np.repeat(np.arange(len(factors)), n_clauses)
    clause_width = width[clause_owner]
    pair_ptr = _ptr(clause_width)  # (clause, scope variable) pairs
    pair_clause = np.repeat(np.arange(len(clauses)), clause_width)
    pair_position = np.arange(int(pair_ptr[-1])) - pair_ptr[pair_clause]
    pair_dim = dim_rows[factors[clause_owner[pair_clause]], pair_position]
    slot_ptr = _ptr(pair_dim)  # (clause, scope variable, value) slots
    kept_clause = np.full(len(literal_ptr) - 1, -1, dtype=np.int64)
    kept_clause[clauses] = np.arange(len(clauses))
    literals = csr_members(literal_ptr, clauses)
    literal_clause = kept_clause[np.repeat(np.arange(len(literal_ptr) - 1), np.diff(literal_ptr))]
    pair = pair_ptr[literal_clause[literals]] + entry_of_literal[literals]
    slot = slot_ptr[pair] + value_of_local[local.literal_variable[literals]]
    positive = local.literal_positive[literals]
    named = np.zeros(int(slot_ptr[-1]), dtype=bool)
    named[slot[positive]] = True
    negatives = np.bincount(pair[~positive], minlength=len(pair_dim))
    hits = np.bincount(slot[~positive], minlength=len(named))
    false_vector = ~named & (hits == np.repeat(negatives, pair_dim))

    out = np.zeros(int(table.sum()), dtype=bool)
    offset = _ptr(table)[:-1]
    first_clause = _ptr(n_clauses)[:-1]
    shape_rows, shape_of = _row_groups(np.column_stack((n_clauses, dim_rows[factors])))
    for g, row in enumerate(shape_rows.tolist()):
        members = np.flatnonzero(shape_of == g)
        dims = [d for d in row[1:] if d > 0]
        size = int(np.prod(dims))
        step = max(1, _CHUNK_CELLS // size)
        for low in range(0, len(members), step):
            part = members[low : low + step]
            sat = np.ones((len(part), *dims), dtype=bool)
            for k in range(row[0]):
                pairs = pair_ptr[first_clause[part] + k]
                false = np.ones((len(part), *dims), dtype=bool)
                for p, d in enumerate(dims):
                    vector = false_vector[slot_ptr[pairs + p][:, None] + np.arange(d)]
                    view = [len(part)] + [1] * len(dims)
                    view[1 + p] = d
                    false &= vector.reshape(view)
                sat &= ~false
            out[offset[part][:, None] + np.arange(size)] = sat.reshape(len(part), size)
    return out
