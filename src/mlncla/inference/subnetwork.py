"""Selecting the part of a ground network that belongs to a set of components.

Inference algorithms work on compact local arrays: variables numbered 0..n-1, and only
the factors, clauses, literals and blocks of the chosen components.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mlncla.grounding.components import Components
from mlncla.grounding.network import GroundNetwork

__all__ = ["LocalNetwork", "csr_members", "select_components"]


@dataclass(frozen=True, eq=False)
class LocalNetwork:
    """Factors over local variables 0..n_variables-1 (``variables`` maps back to atoms)."""

    variables: NDArray[np.int64]  # global variable index (into Components.variables)
    component: NDArray[np.int64]  # local component id of each local variable
    n_components: int
    factors: NDArray[np.int64]  # global factor index
    factor_component: NDArray[np.int64]
    factor_weight: NDArray[np.float64]
    factor_hard: NDArray[np.bool_]
    factor_clause_ptr: NDArray[np.int64]
    clause_literal_ptr: NDArray[np.int64]
    literal_variable: NDArray[np.int64]
    literal_positive: NDArray[np.bool_]
    block_ptr: NDArray[np.int64]
    block_variables: NDArray[np.int64]
    block_component: NDArray[np.int64]

    @property
    def n_variables(self) -> int:
        """The number of local variables."""
        return len(self.variables)

    @property
    def n_factors(self) -> int:
        """The number of factors of the selected components."""
        return len(self.factors)

    @property
    def n_blocks(self) -> int:
        """The number of exactly-one blocks of the selected components."""
        return len(self.block_ptr) - 1


def _ptr(counts: NDArray[np.int64]) -> NDArray[np.int64]:
    return np.concatenate(([0], np.cumsum(counts))).astype(np.int64)


def csr_members(ptr: NDArray[np.int64], rows: NDArray[np.int64]) -> NDArray[np.int64]:
    """Indices of the members of ``rows`` in a CSR layout, in row order."""
    counts = ptr[rows + 1] - ptr[rows]
    if counts.sum() == 0:
        return np.zeros(0, dtype=np.int64)
    starts = np.repeat(ptr[rows], counts)
    offsets = np.arange(counts.sum()) - np.repeat(_ptr(counts)[:-1], counts)
    members: NDArray[np.int64] = (starts + offsets).astype(np.int64)
    return members


def select_components(
    network: GroundNetwork,
    components: Components,
    chosen: NDArray[np.int64],
    weights: NDArray[np.float64],
) -> LocalNetwork:
    """The sub-network of components ``chosen`` (global component ids), renumbered."""
    chosen = np.asarray(chosen, dtype=np.int64)
    local_component = np.full(components.count, -1, dtype=np.int64)
    local_component[chosen] = np.arange(len(chosen))
    var_mask = local_component[components.component_of_variable] >= 0
    variables = np.flatnonzero(var_mask).astype(np.int64)
    local_of_var = np.full(len(components.variables), -1, dtype=np.int64)
    local_of_var[variables] = np.arange(len(variables))

    factors = np.flatnonzero(local_component[components.component_of_factor] >= 0).astype(np.int64)
    clauses = csr_members(network.factor_clause_ptr, factors)
    literals = csr_members(network.clause_literal_ptr, clauses)
    clause_counts = network.factor_clause_ptr[factors + 1] - network.factor_clause_ptr[factors]
    literal_counts = network.clause_literal_ptr[clauses + 1] - network.clause_literal_ptr[clauses]
    literal_variable = local_of_var[components.variable_of(network.literal_atom[literals])]

    blocks = np.flatnonzero(local_component[components.component_of_block] >= 0).astype(np.int64)
    block_members = csr_members(network.block_ptr, blocks)
    block_counts = network.block_ptr[blocks + 1] - network.block_ptr[blocks]
    block_variables = local_of_var[components.variable_of(network.block_atoms[block_members])]

    all_weights = network.factor_weights(weights)
    return LocalNetwork(
        variables=variables,
        component=local_component[components.component_of_variable[variables]],
        n_components=len(chosen),
        factors=factors,
        factor_component=local_component[components.component_of_factor[factors]],
        factor_weight=all_weights[factors],
        factor_hard=network.factor_hard[factors],
        factor_clause_ptr=_ptr(clause_counts),
        clause_literal_ptr=_ptr(literal_counts),
        literal_variable=literal_variable,
        literal_positive=network.literal_positive[literals],
        block_ptr=_ptr(block_counts),
        block_variables=block_variables,
        block_component=local_component[components.component_of_block[blocks]],
    )
