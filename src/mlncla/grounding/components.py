"""Connected components of the ground network over its unknown atoms.

Two unknown atoms are connected when they share a factor or an exactly-one block. Given
the evidence, components are independent, so each is solved on its own: exactly when it is
small, by sampling otherwise. In the affordance MLN every query atom is its own component.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mlncla.grounding.network import GroundNetwork

__all__ = ["Components", "connected_labels", "find_components"]


@dataclass(frozen=True, eq=False)
class Components:
    """``variables`` are the unknown atoms; everything else is indexed by variable."""

    variables: NDArray[np.int64]  # atom id of each variable, ascending
    component_of_variable: NDArray[np.int64]
    component_of_factor: NDArray[np.int64]
    component_of_block: NDArray[np.int64]
    sizes: NDArray[np.int64]  # variables per component

    @property
    def count(self) -> int:
        """The number of components."""
        return len(self.sizes)

    def variable_of(self, atoms: NDArray[np.int64]) -> NDArray[np.int64]:
        """Variable index of each atom id, -1 for atoms fixed by evidence.

        A binary search in ``variables``: no map over all ground atoms is kept (there are
        N^2 Friends atoms for N people, and only the unknown ones matter here).
        """
        return _variable_index(self.variables, atoms)

    def variables_of(self, component: int) -> NDArray[np.int64]:
        """Variable indices (positions in ``variables``) of one component's atoms, ascending."""
        return np.flatnonzero(self.component_of_variable == component)


def _variable_index(variables: NDArray[np.int64], atoms: NDArray[np.int64]) -> NDArray[np.int64]:
    flat = np.atleast_1d(np.asarray(atoms, dtype=np.int64))
    position = np.searchsorted(variables, flat)
    inside = position < len(variables)
    found = np.zeros(flat.shape, dtype=bool)
    found[inside] = variables[position[inside]] == flat[inside]
    return np.where(found, position, -1).astype(np.int64).reshape(np.shape(atoms))


def connected_labels(
    size: int, first: NDArray[np.int64], second: NDArray[np.int64]
) -> NDArray[np.int64]:
    """Each node's component, named by its smallest node, for the undirected edges
    ``first[i] -- second[i]`` over nodes ``0 .. size - 1``.

    Vectorised union-find: every round hooks, for each edge joining two trees, the larger
    root under the smaller one, then compresses every path to its root. Parents only
    decrease, so no cycle can form; a round leaves no edge between two trees only when
    every tree is a whole component. (numpy only: scipy.sparse.csgraph alone costs a
    third of a second to import in every process that infers.)

    >>> connected_labels(6, np.array([0, 4, 2]), np.array([3, 5, 3])).tolist()
    [0, 1, 0, 0, 4, 4]
    """
    parent = np.arange(size, dtype=np.int64)
    first = np.asarray(first, dtype=np.int64)
    second = np.asarray(second, dtype=np.int64)
    while True:
        root_a, root_b = parent[first], parent[second]
        apart = root_a != root_b
        if not apart.any():
            return parent
        low = np.minimum(root_a[apart], root_b[apart])
        high = np.maximum(root_a[apart], root_b[apart])
        np.minimum.at(parent, high, low)
        while True:
            grand = parent[parent]
            if np.array_equal(grand, parent):
                break
            parent = grand


def find_components(network: GroundNetwork) -> Components:
    """Split the unknown atoms of a ground network into connected components.

    Atoms, factors and exactly-one blocks are the nodes of one graph; a literal joins its
    variable to its factor and a block member joins its variable to its block. Components are
    numbered in the order of their first (smallest) variable.

    Parameters
    ----------
    network : GroundNetwork
        A network whose factors mention only unknown atoms (evidence already applied).

    Returns
    -------
    Components
        The unknown atoms and the component of each variable, factor and block.

    Raises
    ------
    AssertionError
        If a factor refers to an atom fixed by evidence (a grounding defect, not user input).
    """
    variables = network.unknown_atoms()
    n_var, n_fac, n_blk = len(variables), network.factor_count, network.block_count
    literal_var = _variable_index(variables, network.literal_atom)
    if np.any(literal_var < 0):
        raise AssertionError("a factor refers to an atom fixed by evidence")
    literal_factor = network.literal_factor()
    block_of_atom = np.repeat(np.arange(n_blk, dtype=np.int64), np.diff(network.block_ptr))
    rows = np.concatenate((literal_var, _variable_index(variables, network.block_atoms)))
    columns = np.concatenate((n_var + literal_factor, n_var + n_fac + block_of_atom))
    size = n_var + n_fac + n_blk
    labels = connected_labels(size, rows, columns)
    # Relabel so components are numbered by their first variable.
    var_labels = labels[:n_var]
    unique, first, inverse = np.unique(var_labels, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    component_of_variable = rank[inverse].astype(np.int64)
    lookup = np.full(labels.max() + 1 if size else 0, -1, dtype=np.int64)
    lookup[unique] = rank
    return Components(
        variables=variables,
        component_of_variable=component_of_variable,
        component_of_factor=lookup[labels[n_var : n_var + n_fac]],
        component_of_block=lookup[labels[n_var + n_fac :]],
        sizes=np.bincount(component_of_variable, minlength=len(unique)).astype(np.int64),
    )
