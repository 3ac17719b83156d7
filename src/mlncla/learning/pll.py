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

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix, vstack
from scipy.special import expit

from mlncla.errors import HardConstraintError, MlnclaError
from mlncla.grounding import ground
from mlncla.model.evidence import Evidence
from mlncla.model.mln import MLN

__all__ = ["PseudoLikelihood", "flip_deltas"]

WEIGHTINGS = ("predicate", "none")


def _flip_deltas(
    mln: MLN, world: Evidence
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.bool_]]:
    """(atom, formula, delta) triples of the sparse Delta, and atoms pinned by hard formulas."""
    everything_unknown = Evidence(
        world.index,
        np.full(world.index.size, -1, dtype=np.int8),
        closed_world=frozenset(),
        query=frozenset(p.name for p in world.signature.predicates),
        databases=world.databases,
    )
    net = ground(mln, everything_unknown)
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
        bad = int(formula[np.flatnonzero(hard & ~before)[0]])
        raise HardConstraintError(
            f"the training data violates hard formula {bad + 1}",
            hint="check the hard formulas against the training data",
        )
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


def _softplus(z: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.maximum(z, 0.0) + np.log1p(np.exp(-np.abs(z)))


@dataclass(frozen=True, eq=False)
class PseudoLikelihood:
    delta: csr_matrix  # atoms x formulas
    atom_weight: NDArray[np.float64]
    delta_t: csr_matrix = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "delta_t", self.delta.T.tocsr())

    @classmethod
    def from_worlds(
        cls,
        mln: MLN,
        worlds: Sequence[Evidence],
        *,
        predicates: Sequence[str] | None = None,
        weighting: str = "predicate",
    ) -> PseudoLikelihood:
        if weighting not in WEIGHTINGS:
            raise MlnclaError(
                f"unknown PLL weighting {weighting!r} (valid: {', '.join(WEIGHTINGS)})"
            )
        matrices, weights = [], []
        n_formulas = len(mln)
        for world in worlds:
            atoms, formulas, deltas, pinned = _flip_deltas(mln, world)
            index = world.index
            modelled = predicates or [p.name for p in world.signature.predicates]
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
            rows = np.flatnonzero(keep)
            row_of_atom = np.full(index.size, -1, dtype=np.int64)
            row_of_atom[rows] = np.arange(len(rows))
            mask = keep[atoms]
            matrix = csr_matrix(
                (deltas[mask], (row_of_atom[atoms[mask]], formulas[mask])),
                shape=(len(rows), n_formulas),
            )
            matrix.sum_duplicates()
            matrices.append(matrix)
            weights.append(per_atom[rows])
        return cls(vstack(matrices).tocsr(), np.concatenate(weights))

    def value_and_gradient(self, w: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        z = self.delta @ w
        value = -float(np.dot(self.atom_weight, _softplus(z)))
        return value, -(self.delta_t @ (self.atom_weight * expit(z)))

    def hessian_vector(self, w: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        s = expit(self.delta @ w)
        hv = self.delta_t @ (self.atom_weight * s * (1 - s) * (self.delta @ v))
        return -np.asarray(hv, dtype=np.float64)

    def hessian_diagonal(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        s = expit(self.delta @ w)
        return -np.asarray(
            self.delta.multiply(self.delta).T @ (self.atom_weight * s * (1 - s))
        ).ravel()
