"""Pseudo-likelihood with exactly-one blocks (Alchemy's ``learnwts`` on ``P(x, y!)``).

Flipping one atom of a block breaks it, so a block is one variable: its term is the
conditional of the block's observed value given the rest of the world,

    log P(b = t | MB(b)) = - log (1 + sum_{v != t} exp(Delta_{b,v} . w)),

Delta_{b,v} = n(x with t false and v true) - n(x), weighted by the sum of its atoms'
weights a_l (Alchemy adds the block's term once per atom; with ``weighting="predicate"``
that is the block's share of its predicate). An atom outside blocks is a group of one
alternative, and the sum reduces to the softplus of plain PLL. Over groups g of rows r,
with p_r = exp(z_r) / (1 + sum_{g} exp(z)) and z = Delta w:

    value    = - sum_g a_g log(1 + sum_{r in g} exp(z_r))
    gradient = - Delta^T (a p)
    H v      = - Delta^T (a p (u - m_g)),   u = Delta v,  m_g = sum_{r in g} p_r u_r

Delta_{b,v} is the sum of the single flips of t and v, exact when no ground formula holds
two atoms of one block; :func:`block_rows` refuses formulas that could.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix

from mlncla.errors import HardConstraintError, MlnclaError
from mlncla.logic.analysis import atoms
from mlncla.model.evidence import Evidence
from mlncla.model.mln import MLN
from mlncla.syntax.printer import format_formula

__all__ = ["block_rows", "grouped_hessian", "grouped_hessian_vector", "grouped_value"]


def block_atoms(mln: MLN, world: Evidence, modelled: Sequence[str]) -> list[NDArray[np.int64]]:
    """Per modelled ``!`` predicate with atoms, its blocks as an (n_blocks, k) id matrix.

    Raises
    ------
    MlnclaError
        A formula has two atoms of one block predicate (the sum of flips would not be
        the block move).
    HardConstraintError
        A block of the training world has no true atom, or several.
    """
    index = world.index
    out = []
    for decl in world.signature.predicates:
        if decl.block is None or decl.name not in modelled or index.count(decl.name) == 0:
            continue
        for template in mln.templates:
            if sum(a.predicate == decl.name for a in atoms(template.formula)) > 1:
                raise MlnclaError(
                    f"generative learning of '{format_formula(template.formula)}' is not "
                    f"supported: it has two atoms of {decl.name}, whose '!' makes a block "
                    "one variable",
                    hint="learn discriminatively (-d), or drop the '!' from the declaration",
                )
        shape = index.shapes[decl.name]
        local = np.arange(index.count(decl.name), dtype=np.int64).reshape(shape)
        ids: NDArray[np.int64] = np.moveaxis(local, decl.block, -1).reshape(-1, shape[decl.block])
        ids = ids + index.offsets[decl.name]
        n_true = (world.values[ids] == 1).sum(axis=1)
        if np.any(n_true != 1):
            row = int(np.flatnonzero(n_true != 1)[0])
            raise HardConstraintError(
                f"the training data has {int(n_true[row])} true atoms in the block of "
                f"{index.format_atom(int(ids[row, 0]))} ({decl.name} is marked '!': exactly "
                "one must be true)",
                span=decl.span,
                hint="give each block one true atom, or drop the '!' from the declaration",
            )
        out.append(ids)
    return out


def block_rows(
    singles: csr_matrix,
    row_of_atom: NDArray[np.int64],
    blocks: Sequence[NDArray[np.int64]],
    world: Evidence,
    pinned: NDArray[np.bool_],
) -> tuple[csr_matrix, NDArray[np.int64], NDArray[np.int64]]:
    """The alternative rows Delta_{b,v} of every block (from the single-flip rows of
    its atoms), the block of each row, and each block's true atom.

    An alternative whose flips a hard formula pins is left out (the move would break it).
    """
    firsts, seconds, owners, trues = [], [], [], []
    count = 0
    for ids in blocks:
        true_col = np.argmax(world.values[ids] == 1, axis=1)
        true_atom = ids[np.arange(len(ids)), true_col]
        others = ids[world.values[ids] != 1].reshape(len(ids), -1)
        owner = np.repeat(np.arange(len(ids), dtype=np.int64) + count, others.shape[1])
        first = np.repeat(true_atom, others.shape[1])
        second = others.ravel()
        keep = ~pinned[first] & ~pinned[second]
        firsts.append(first[keep])
        seconds.append(second[keep])
        owners.append(owner[keep])
        trues.append(true_atom)
        count += len(ids)
    first = np.concatenate(firsts) if firsts else np.zeros(0, np.int64)
    second = np.concatenate(seconds) if seconds else np.zeros(0, np.int64)
    n = len(first)
    pick = csr_matrix(
        (
            np.ones(2 * n),
            (
                np.repeat(np.arange(n), 2),
                np.column_stack((row_of_atom[first], row_of_atom[second])).ravel(),
            ),
        ),
        shape=(n, singles.shape[0]),
    )
    owner = np.concatenate(owners) if owners else np.zeros(0, np.int64)
    true_atoms = np.concatenate(trues) if trues else np.zeros(0, np.int64)
    return (pick @ singles).tocsr(), owner, true_atoms


def _group_terms(
    z: NDArray[np.float64], starts: NDArray[np.int64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per group log(1 + sum exp z) (stable), and per row p = exp(z - that)."""
    sizes = np.diff(np.append(starts, len(z)))
    top = np.maximum(np.maximum.reduceat(z, starts), 0.0) if len(z) else np.zeros(0)
    shifted = np.exp(z - np.repeat(top, sizes))
    log_sum = top + np.log(np.exp(-top) + np.add.reduceat(shifted, starts))
    return log_sum, np.exp(z - np.repeat(log_sum, sizes))


def grouped_value(
    delta: csr_matrix,
    row_weight: NDArray[np.float64],
    starts: NDArray[np.int64],
    w: NDArray[np.float64],
) -> tuple[float, NDArray[np.float64]]:
    """The value and gradient of the grouped pseudo-log-likelihood (see the module)."""
    if not delta.shape[0]:
        return 0.0, np.zeros(delta.shape[1])
    log_sum, p = _group_terms(delta @ w, starts)
    value = -float(np.dot(row_weight[starts], log_sum))
    return value, -np.asarray(delta.T @ (row_weight * p), dtype=np.float64)


def grouped_hessian_vector(
    delta: csr_matrix,
    row_weight: NDArray[np.float64],
    starts: NDArray[np.int64],
    w: NDArray[np.float64],
    v: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The Hessian of the grouped pseudo-log-likelihood at ``w`` times ``v`` (the arguments are
    those of :func:`grouped_value`)."""
    if not delta.shape[0]:
        return np.zeros(delta.shape[1])
    _, p = _group_terms(delta @ w, starts)
    u = delta @ v
    sizes = np.diff(np.append(starts, len(u)))
    mean = np.repeat(np.add.reduceat(p * u, starts), sizes)
    return -np.asarray(delta.T @ (row_weight * p * (u - mean)), dtype=np.float64)


def grouped_hessian(
    delta: csr_matrix,
    row_weight: NDArray[np.float64],
    starts: NDArray[np.int64],
    w: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The Hessian matrix and its diagonal."""
    n = delta.shape[1]
    if not delta.shape[0]:
        return np.zeros((n, n)), np.zeros(n)
    _, p = _group_terms(delta @ w, starts)
    sizes = np.diff(np.append(starts, delta.shape[0]))
    group_of = np.repeat(np.arange(len(starts)), sizes)
    means = csr_matrix((p, (group_of, np.arange(len(p)))), shape=(len(starts), len(p))) @ delta
    a = row_weight[starts]
    weighted = delta.multiply((row_weight * p)[:, None]).tocsr()
    outer = means.multiply(a[:, None]).tocsr()
    matrix = np.asarray((delta.T @ weighted).toarray()) - np.asarray((means.T @ outer).toarray())
    squared = delta.multiply(delta).multiply((row_weight * p)[:, None])
    diagonal = (
        np.asarray(squared.sum(axis=0)).ravel()
        - np.asarray(means.multiply(means).multiply(a[:, None]).sum(axis=0)).ravel()
    )
    return -matrix, -diagonal
