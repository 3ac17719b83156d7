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
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix, vstack

from mlncla.errors import HardConstraintError, MlnclaError
from mlncla.grounding import GroundNetwork, ground
from mlncla.learning.block_pll import (
    block_atoms,
    block_rows,
    grouped_hessian,
    grouped_hessian_vector,
    grouped_value,
)
from mlncla.logic.formula import Constant
from mlncla.logic.transform import substitute
from mlncla.model.evidence import Evidence
from mlncla.model.mln import MLN
from mlncla.numeric import logistic, softplus
from mlncla.syntax.printer import format_formula

__all__ = ["PseudoLikelihood", "flip_deltas"]

WEIGHTINGS = ("predicate", "none")


def _everything_unknown(world: Evidence) -> Evidence:
    return Evidence(
        world.index,
        np.full(world.index.size, -1, dtype=np.int8),
        closed_world=frozenset(),
        query=frozenset(p.name for p in world.signature.predicates),
        databases=world.databases,
    )


def _template_pieces(mln: MLN, template: int, first: int, count: int) -> Iterator[tuple[int, MLN]]:
    """The formulas of one template as small MLNs ``(first formula, MLN)``, in order.

    A template with ``+`` variables is split over the constants of its first one: its
    formulas run row-major over the ``+`` domains, so each constant's formulas are a
    contiguous block, the expansion of the template with that constant filled in (the
    affordance templates give 22, 33, 4, 3 and 22 pieces).
    """
    source = mln.templates[template]
    block = mln.formulas[first : first + count]
    plus = source.plus_variables
    if not plus or count == 1:
        pieces = [(first, source, [replace(f, template=0) for f in block])]
    else:
        variable = plus[0]
        domain = dict(source.variable_domains)[variable]
        size = len(mln.signature.domain(domain).constants)
        stride = count // size
        pieces = []
        for k in range(size):
            members = block[k * stride : (k + 1) * stride]
            constant = members[0].binding[0][1]
            piece = replace(
                source,
                formula=substitute(source.formula, {variable: Constant(constant)}),
                variable_domains=tuple(p for p in source.variable_domains if p[0] != variable),
            )
            formulas = [replace(f, template=0, binding=f.binding[1:]) for f in members]
            pieces.append((first + k * stride, piece, formulas))
    for start, piece, formulas in pieces:
        n = len(formulas)
        yield (
            start,
            MLN(
                mln.signature,
                (piece,),
                formulas,
                mln.weights[start : start + n],
                mln.hard[start : start + n],
            ),
        )


def _piece_flips(
    piece: MLN, unknown: Evidence, world: Evidence, pinned: NDArray[np.bool_]
) -> tuple[NDArray[np.int32], NDArray[np.int32], NDArray[np.float32]]:
    """One piece's non-zero flip deltas (the vectorised construction, on a network small
    enough that its temporaries stay small)."""
    atoms, formulas, deltas, held = _network_flips(ground(piece, unknown), world)
    pinned |= held
    # int32 ids, float32 deltas (small integers: exact) halve what the pieces hold
    return atoms.astype(np.int32), formulas.astype(np.int32), deltas.astype(np.float32)


Pieces = list[tuple[NDArray[np.int32], NDArray[np.int32], NDArray[np.float32]]]


def _flip_pieces(mln: MLN, world: Evidence) -> tuple[Pieces, NDArray[np.bool_]]:
    """The sparse Delta's (atom, formula, delta) entries, one piece of a template at a
    time (see :func:`_template_pieces`), and the atoms pinned by hard formulas.

    Each piece is grounded (with every atom unknown) and reduced to its non-zero flip
    deltas before the next, so memory follows the output, not the network.
    """
    everything_unknown = _everything_unknown(world)
    pinned = np.zeros(world.index.size, dtype=bool)
    pieces: Pieces = []
    first = 0
    for template, count in enumerate(mln.template_sizes()):
        if count:
            for start, piece in _template_pieces(mln, template, first, count):
                try:
                    found = _piece_flips(piece, everything_unknown, world, pinned)
                except _HardViolationError as violation:
                    raise _violated(mln, start + violation.formula) from None
                pieces.append((found[0], found[1] + np.int32(start), found[2]))
        first += count
    return pieces, pinned


def _flip_deltas(
    mln: MLN, world: Evidence
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.bool_]]:
    """(atom, formula, delta) triples of the sparse Delta, and atoms pinned by hard formulas."""
    pieces, pinned = _flip_pieces(mln, world)
    if not pieces:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0), pinned
    return (
        np.concatenate([p[0] for p in pieces]).astype(np.int64),
        np.concatenate([p[1] for p in pieces]).astype(np.int64),
        np.concatenate([p[2] for p in pieces]).astype(np.float64),
        pinned,
    )


def _flip_deltas_reference(
    mln: MLN, world: Evidence
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.bool_]]:
    """The twin of :func:`_flip_deltas`: the whole network at once."""
    try:
        return _network_flips(ground(mln, _everything_unknown(world)), world)
    except _HardViolationError as violation:
        raise _violated(mln, violation.formula) from None


def _violated(mln: MLN, formula: int) -> HardConstraintError:
    template = mln.templates[mln.formulas[formula].template]
    return HardConstraintError(
        "the training data violates the hard formula "
        f"'{format_formula(mln.formulas[formula].formula)}'",
        span=template.span,
        hint="fix the training data, or make the formula soft by giving it a weight",
    )


class _HardViolationError(Exception):
    """A hard formula (index within the grounded MLN) is false in the world."""

    def __init__(self, formula: int) -> None:
        self.formula = formula


def _network_flips(
    net: GroundNetwork, world: Evidence
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.bool_]]:
    """(atom, formula, delta) of every non-zero flip delta of the network's factors in the
    fully observed ``world``, and the atoms pinned by hard factors (vectorised: each
    factor's literals are re-evaluated with each of its atoms flipped)."""
    values = world.values
    lit_true = (values[net.literal_atom] == 1) == net.literal_positive
    clause_starts = net.clause_literal_ptr[:-1]
    factor_starts = net.factor_clause_ptr[:-1]
    n_lit = net.literal_count
    if n_lit == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0), np.zeros(world.index.size, dtype=bool)
    clause_true = np.logical_or.reduceat(lit_true, clause_starts)
    factor_true = np.logical_and.reduceat(clause_true, factor_starts)
    literal_factor = net.literal_factor()
    # One (factor, atom) pair per distinct atom of each factor.
    pair_keys = np.sort(literal_factor * world.index.size + net.literal_atom)
    pair_keys = pair_keys[np.concatenate(([True], pair_keys[1:] != pair_keys[:-1]))]
    pair_factor = pair_keys // world.index.size
    pair_atom = pair_keys % world.index.size
    # Expand each pair to its factor's literals and re-evaluate with the atom flipped.
    first = net.clause_literal_ptr[net.factor_clause_ptr[pair_factor]]
    last = net.clause_literal_ptr[net.factor_clause_ptr[pair_factor + 1]]
    lengths = last - first
    pair_of = np.repeat(np.arange(len(pair_keys)), lengths)
    literal = np.repeat(first, lengths) + (
        np.arange(lengths.sum()) - np.repeat(np.cumsum(lengths) - lengths, lengths)
    )
    flipped = lit_true[literal] ^ (net.literal_atom[literal] == pair_atom[pair_of])
    clause_of_literal = np.repeat(np.arange(net.clause_count), np.diff(net.clause_literal_ptr))
    clause_key = pair_of * net.clause_count + clause_of_literal[literal]
    boundaries = np.concatenate(([0], np.flatnonzero(np.diff(clause_key)) + 1))
    clause_value = np.logical_or.reduceat(flipped, boundaries)
    clause_pair = pair_of[boundaries]
    pair_bounds = np.concatenate(([0], np.flatnonzero(np.diff(clause_pair)) + 1))
    factor_flipped = np.logical_and.reduceat(clause_value, pair_bounds)
    before = factor_true[pair_factor]
    change = factor_flipped.astype(np.float64) - before.astype(np.float64)
    formula = net.factor_formula[pair_factor]
    hard = net.mln.hard[formula]
    if np.any(hard & ~before):
        raise _HardViolationError(int(formula[np.flatnonzero(hard & ~before)[0]]))
    pinned = np.zeros(world.index.size, dtype=bool)
    pinned[pair_atom[hard & (change < 0)]] = True
    soft = ~hard & (change != 0)
    return (
        pair_atom[soft],
        formula[soft],
        change[soft] * net.factor_multiplicity[pair_factor[soft]],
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


def _csr(pieces: Pieces, shape: tuple[int, int]) -> csr_matrix:
    """One CSR matrix of the (row, column, value) pieces; entries of one (row, column)
    are summed (an atom's delta for a formula adds over the formula's groundings).

    Built by a counting sort straight into the CSR arrays, each piece freed once placed,
    so the peak is the matrix and the pieces, with no concatenated copy in between.
    """
    n_rows = shape[0]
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

        Raises
        ------
        MlnclaError
            For an unknown ``weighting``, or a formula with two atoms of one ``!`` block
            predicate.
        HardConstraintError
            If a training world violates a hard formula, or one of its blocks does not have
            exactly one true atom.
        """
        if weighting not in WEIGHTINGS:
            raise MlnclaError(
                f"unknown PLL weighting {weighting!r} (valid: {', '.join(WEIGHTINGS)})"
            )
        matrices, weights, starts = [], [], []
        n_formulas = len(mln)
        grouped = False
        for world in worlds:
            pieces, pinned = _flip_pieces(mln, world)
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
