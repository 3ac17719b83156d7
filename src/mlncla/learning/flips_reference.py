"""The in-memory construction of the pseudo-likelihood's flip deltas: the naive twin of
:mod:`mlncla.learning.flips`.

Each formula template (or each constant of its first ``+`` variable) is grounded with every
atom unknown, so that the network holds every grounding, and each factor is re-evaluated
with each of its atoms flipped. Memory follows the largest template's groundings.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from mlncla.errors import HardConstraintError
from mlncla.grounding import GroundNetwork, ground
from mlncla.logic.formula import Constant
from mlncla.logic.transform import substitute
from mlncla.model.evidence import Evidence
from mlncla.model.mln import MLN
from mlncla.syntax.printer import format_formula

__all__ = ["Pieces", "flip_pieces", "network_flips", "reference_flips", "violated"]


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
    atoms, formulas, deltas, held = network_flips(ground(piece, unknown), world)
    pinned |= held
    # int32 ids, float32 deltas (small integers: exact) halve what the pieces hold
    return atoms.astype(np.int32), formulas.astype(np.int32), deltas.astype(np.float32)


Pieces = list[tuple[NDArray[np.int32], NDArray[np.int32], NDArray[np.float32]]]


def flip_pieces(mln: MLN, world: Evidence) -> tuple[Pieces, NDArray[np.bool_]]:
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
                    raise violated(mln, start + violation.formula) from None
                pieces.append((found[0], found[1] + np.int32(start), found[2]))
        first += count
    return pieces, pinned


def reference_flips(
    mln: MLN, world: Evidence
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.bool_]]:
    """The twin of :func:`_flip_deltas`: the whole network at once."""
    try:
        return network_flips(ground(mln, _everything_unknown(world)), world)
    except _HardViolationError as violation:
        raise violated(mln, violation.formula) from None


def violated(mln: MLN, formula: int) -> HardConstraintError:
    """The error for training data that makes the hard formula ``formula`` false, at the
    line of its template."""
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


def network_flips(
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
