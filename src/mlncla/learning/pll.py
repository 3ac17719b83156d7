"""Weighted pseudo-log-likelihood (Besag; Richardson & Domingos 2006), Alchemy's generative
objective.

For every ground atom l of the modelled predicates, with Delta_l = n(x with l flipped) -
n(x) (a sparse row over formulas):

    PLL(w)  = sum_l a_l log P(x_l | MB(x_l)) = - sum_l a_l softplus(Delta_l . w)
    grad    = - Delta^T (a * sigmoid(Delta w))
    Hessian = - Delta^T diag(a * s (1 - s)) Delta

With ``weighting="predicate"`` (Alchemy's default) every predicate contributes equally:
a_l = 1 / N_p(l), N_p being the number of ground atoms of l's predicate, so each
predicate adds its *mean* log conditional likelihood (and the prior weighs accordingly
more); ``weighting="none"`` gives plain PLL (a_l = 1). Atoms whose flip would make a hard
ground formula false are certain given their blanket and drop out.

Delta is built by :mod:`mlncla.learning.flips` from only the groundings one flip can change,
streamed from the join in chunks (its twin, :mod:`mlncla.learning.flips_reference`, grounds
every binding in memory); for learning, identical rows are then merged
(:meth:`PseudoLikelihood.merged`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix, vstack

from mlncla.errors import MlnclaError
from mlncla.learning.block_pll import (
    block_atoms,
    block_rows,
    grouped_hessian,
    grouped_hessian_vector,
    grouped_value,
)
from mlncla.learning.flips import streamed_flips
from mlncla.learning.flips_reference import Pieces, flip_pieces, reference_flips
from mlncla.model.evidence import Evidence
from mlncla.model.mln import MLN
from mlncla.numeric import logistic, softplus

__all__ = ["PseudoLikelihood", "flip_deltas"]

WEIGHTINGS = ("predicate", "none")
FLIPS = ("streamed", "network")
MAX_LITERALS = 200_000_000  # as GroundingOptions.max_literals
CHUNK_LITERALS = 4_000_000  # as GroundingOptions.chunk_literals
_flip_deltas_reference = reference_flips


def _pieces(
    mln: MLN, world: Evidence, flips: str, max_literals: int, chunk_literals: int
) -> tuple[Pieces, NDArray[np.bool_]]:
    """The Delta's entries by the streamed join (default) or the in-memory network twin."""
    if flips == "network":
        return flip_pieces(mln, world)
    return streamed_flips(mln, world, max_literals=max_literals, chunk_literals=chunk_literals)


def _flip_deltas(
    mln: MLN, world: Evidence
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.bool_]]:
    """(atom, formula, delta) triples of the sparse Delta, and atoms pinned by hard formulas."""
    pieces, pinned = _pieces(mln, world, "streamed", MAX_LITERALS, CHUNK_LITERALS)
    if not pieces:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0), pinned
    return (
        np.concatenate([p[0] for p in pieces]).astype(np.int64),
        np.concatenate([p[1] for p in pieces]).astype(np.int64),
        np.concatenate([p[2] for p in pieces]).astype(np.float64),
        pinned,
    )


def flip_deltas(
    mln: MLN, world: Evidence
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.bool_]]:
    """The sparse Delta of one fully observed world, as :class:`PseudoLikelihood` builds it.

    Returns ``(atom, formula, delta)`` triples (one per atom and formula whose flip changes
    the formula's count) and a mask of the atoms pinned by hard formulas. Structure search
    builds its Delta with it, and checks its own candidate columns against it.

    Raises
    ------
    HardConstraintError
        If the world violates a hard formula.
    """
    return _flip_deltas(mln, world)


def _coalesced(pieces: Pieces, size: int) -> Pieces:
    """The pieces in order, runs of consecutive pieces smaller than ``size`` joined (taken
    out of ``pieces``, so that a joined piece's parts are freed)."""
    out: Pieces = []
    run: Pieces = []
    while pieces:
        piece = pieces.pop(0)
        if len(piece[0]) >= size:
            out.append(piece)
            continue
        run.append(piece)
        if sum(len(p[0]) for p in run) >= size:
            out.append(_joined(run))
            run = []
    if run:
        out.append(_joined(run))
    return out


def _joined(run: Pieces) -> tuple[NDArray[np.int32], NDArray[np.int32], NDArray[np.float32]]:
    if len(run) == 1:
        return run[0]
    joined = tuple(np.concatenate([p[k] for p in run]) for k in range(3))
    return joined[0], joined[1], joined[2]


def _csr(pieces: Pieces, shape: tuple[int, int]) -> csr_matrix:
    """One CSR matrix of the (row, column, value) pieces; entries of one (row, column)
    are summed (an atom's delta for a formula adds over the formula's groundings).

    Built by a counting sort straight into the CSR arrays, each piece freed once placed,
    so the peak is the matrix and the pieces, with no concatenated copy in between. Small
    pieces are joined first (each pass costs the number of rows, and there are many
    small ones): the copies stay below a quarter of the rows.
    """
    n_rows = shape[0]
    pieces = _coalesced(pieces, max(1, n_rows // 4))
    counts = np.zeros(n_rows, dtype=np.int64)
    for row, _, _ in pieces:
        counts += np.bincount(row, minlength=n_rows)
    indptr = np.zeros(n_rows + 1, dtype=np.int64)
    np.cumsum(counts, out=indptr[1:])
    indices = np.empty(int(indptr[-1]), dtype=np.int32)
    data = np.empty(int(indptr[-1]), dtype=np.float64)
    filled = indptr[:-1].copy()
    while pieces:
        row, column, value = pieces.pop(0)
        order = np.argsort(row, kind="stable")
        row, column, value = row[order], column[order], value[order]
        starts = np.flatnonzero(np.diff(row, prepend=-1))
        rank = np.arange(len(row)) - np.repeat(starts, np.diff(np.append(starts, len(row))))
        position = filled[row] + rank
        indices[position] = column
        data[position] = value
        filled += np.bincount(row, minlength=n_rows)
    matrix = csr_matrix((data, indices, indptr), shape=shape)
    matrix.sum_duplicates()
    return matrix


def _merge_rows(
    delta: csr_matrix, weight: NDArray[np.float64]
) -> tuple[csr_matrix, NDArray[np.float64]]:
    """The distinct rows of ``delta`` (CSR, canonical) and the summed weight of each."""
    delta = delta.tocsr()
    delta.sum_duplicates()
    data = delta.data
    largest = float(np.abs(data).max(initial=0.0))
    if largest >= 2**20 or not np.array_equal(data, np.round(data)):
        return delta, weight  # deltas are small integers; anything else is left alone
    span = 2 * int(largest) + 1
    code = delta.indices.astype(np.int64) * span + (data.astype(np.int64) + span // 2)
    base = delta.shape[1] * span  # codes are below it
    counts = np.diff(delta.indptr)
    inverse = np.empty(delta.shape[0], dtype=np.int64)
    representative = []
    found = 0
    for k in np.unique(counts):
        rows = np.flatnonzero(counts == k)
        if k == 0:  # every empty row is the same row
            first, owner = rows[:1], np.zeros(len(rows), dtype=np.int64)
        else:
            table = code[delta.indptr[rows][:, None] + np.arange(k)]
            if base**k < 2**62:  # one integer per row: a flat sort, not a row-wise one
                table = table @ (base ** np.arange(k - 1, -1, -1, dtype=np.int64))
            _, index, owner = np.unique(table, axis=0, return_index=True, return_inverse=True)
            first = rows[index]
        inverse[rows] = found + owner.ravel()
        representative.append(first)
        found += len(first)
    rows = np.concatenate(representative) if representative else np.zeros(0, np.int64)
    merged = np.bincount(inverse, weights=weight, minlength=found).astype(np.float64)
    return delta[rows], merged


@dataclass(frozen=True, eq=False)
class PseudoLikelihood:
    """The (weighted) PLL objective; with ``!`` blocks its rows are grouped (see
    :mod:`mlncla.learning.block_pll`: ``group_starts`` holds each group's first row)."""

    delta: csr_matrix  # atoms (or block alternatives) x formulas
    atom_weight: NDArray[np.float64]
    group_starts: NDArray[np.int64] | None = None

    @classmethod
    def from_worlds(
        cls,
        mln: MLN,
        worlds: Sequence[Evidence],
        *,
        predicates: Sequence[str] | None = None,
        weighting: str = "predicate",
        flips: str = "streamed",
        max_literals: int = MAX_LITERALS,
        chunk_literals: int = CHUNK_LITERALS,
    ) -> PseudoLikelihood:
        """The PLL of the training ``worlds`` under ``mln``'s formulas.

        Parameters
        ----------
        mln
            The formulas whose weights are learned.
        worlds
            The fully observed training worlds.
        predicates
            The predicates whose atoms are modelled (None: all of each world's signature).
        weighting
            ``"predicate"`` weights each atom by 1 / (its predicate's atom count), so every
            predicate counts the same; ``"none"`` gives every atom weight 1.
        flips
            How the flip deltas are found: ``"streamed"`` enumerates, a chunk of about
            ``chunk_literals`` literals at a time, only the groundings a flip can change
            (:mod:`mlncla.learning.flips`), refusing more than ``max_literals`` candidate
            literals; ``"network"`` grounds every binding in memory (the twin).

        Raises
        ------
        GroundingLimitError
            If the streamed enumeration would evaluate more than ``max_literals`` literals.
        MlnclaError
            For an unknown ``weighting`` or ``flips``, or a formula with two atoms of one
            ``!`` block predicate.
        HardConstraintError
            If a training world violates a hard formula, or one of its blocks does not have
            exactly one true atom.
        """
        if weighting not in WEIGHTINGS:
            raise MlnclaError(
                f"unknown PLL weighting {weighting!r} (valid: {', '.join(WEIGHTINGS)})"
            )
        if flips not in FLIPS:
            raise MlnclaError(f"unknown PLL flips {flips!r} (valid: {', '.join(FLIPS)})")
        matrices, weights, starts = [], [], []
        n_formulas = len(mln)
        grouped = False
        for world in worlds:
            pieces, pinned = _pieces(mln, world, flips, max_literals, chunk_literals)
            index = world.index
            modelled = predicates or [p.name for p in world.signature.predicates]
            blocks = block_atoms(mln, world, modelled)
            keep = np.zeros(index.size, dtype=bool)
            per_atom = np.zeros(index.size)
            for name in modelled:
                span = index.span_of(name)
                keep[span.start : span.stop] = True
                if weighting == "predicate" and index.count(name):
                    per_atom[span.start : span.stop] = 1.0 / index.count(name)
                else:
                    per_atom[span.start : span.stop] = 1.0
            keep &= ~pinned
            in_block = np.zeros(index.size, dtype=bool)
            for ids in blocks:
                in_block[ids.ravel()] = True
            rows = np.flatnonzero(keep | in_block)
            row_of_atom = np.full(index.size, -1, dtype=np.int32)
            row_of_atom[rows] = np.arange(len(rows), dtype=np.int32)
            for k, (atom, formula, delta) in enumerate(pieces):
                row = row_of_atom[atom]
                mask = row >= 0
                pieces[k] = (row[mask], formula[mask], delta[mask])
            matrix = _csr(pieces, (len(rows), n_formulas))
            del pieces
            if not blocks:
                matrices.append(matrix)
                weights.append(per_atom[rows])
                starts.append(np.arange(len(rows), dtype=np.int64))
                continue
            grouped = True
            plain = rows[keep[rows] & ~in_block[rows]]
            alternatives, owner, _ = block_rows(
                matrix, row_of_atom.astype(np.int64), blocks, world, pinned
            )
            block_weight = np.concatenate([per_atom[ids].sum(axis=1) for ids in blocks])
            matrices.append(vstack([matrix[row_of_atom[plain]], alternatives]).tocsr())
            weights.append(np.concatenate((per_atom[plain], block_weight[owner])))
            first = np.flatnonzero(np.diff(owner, prepend=-1)) if len(owner) else owner
            starts.append(np.concatenate((np.arange(len(plain)), len(plain) + first)))
        delta = matrices[0] if len(matrices) == 1 else vstack(matrices).tocsr()
        if not grouped:
            return cls(delta, np.concatenate(weights))
        offsets = np.cumsum([0] + [m.shape[0] for m in matrices[:-1]])
        group_starts = np.concatenate([s + o for s, o in zip(starts, offsets, strict=True)])
        return cls(delta, np.concatenate(weights), group_starts.astype(np.int64))

    def merged(self) -> PseudoLikelihood:
        """The same objective with identical rows of Delta merged into one, weighted by the
        sum of their weights (with ``!`` blocks: unchanged).

        The value, gradient and Hessian are sums over rows of a row's weight times a
        function of the row alone, so merging is exact (up to the order of summation). An
        atom's row is its pattern of flip deltas, and the atoms of a relational model share
        few patterns: most of a predicate's atoms are false and touch the same groundings.
        """
        if self.group_starts is not None:
            return self
        delta, weight = _merge_rows(self.delta, self.atom_weight)
        return PseudoLikelihood(delta, weight)

    def value_and_gradient(self, w: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        """The (weighted) pseudo-log-likelihood at ``w`` and its gradient."""
        if self.group_starts is not None:
            return grouped_value(self.delta, self.atom_weight, self.group_starts, w)
        z = self.delta @ w
        value = -float(np.dot(self.atom_weight, softplus(z)))
        # delta.T is a CSC view of the same arrays: no transposed copy is kept.
        return value, -(self.delta.T @ (self.atom_weight * logistic(z)))

    def hessian_vector(self, w: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """The Hessian of the pseudo-log-likelihood at ``w`` times ``v``."""
        if self.group_starts is not None:
            return grouped_hessian_vector(self.delta, self.atom_weight, self.group_starts, w, v)
        s = logistic(self.delta @ w)
        hv = self.delta.T @ (self.atom_weight * s * (1 - s) * (self.delta @ v))
        return -np.asarray(hv, dtype=np.float64)

    def hessian_matrix(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        """The dense Hessian of the pseudo-log-likelihood at ``w``."""
        if self.group_starts is not None:
            return grouped_hessian(self.delta, self.atom_weight, self.group_starts, w)[0]
        s = logistic(self.delta @ w)
        weighted = self.delta.multiply((self.atom_weight * s * (1 - s))[:, None]).tocsr()
        return -np.asarray((self.delta.T @ weighted).toarray(), dtype=np.float64)

    def hessian_diagonal(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        """The diagonal of the pseudo-log-likelihood's Hessian at ``w``."""
        if self.group_starts is not None:
            return grouped_hessian(self.delta, self.atom_weight, self.group_starts, w)[1]
        s = logistic(self.delta @ w)
        squared = csr_matrix(
            (self.delta.data**2, self.delta.indices, self.delta.indptr), shape=self.delta.shape
        )
        return -np.asarray(squared.T @ (self.atom_weight * s * (1 - s))).ravel()
