"""The atoms that leave a literal unsatisfied, read from the evidence array.

For a literal ``l`` on predicate ``P`` the set ``U(l)`` holds the atoms of ``P`` that match
its argument pattern (constants fixed) and whose value is not the one that makes ``l``
true: the unknown and true atoms for ``!P(...)``, the unknown and false ones for ``P(...)``.
Counting them lets the join planner (:mod:`mlncla.grounding.join`) pick selective literals;
listing them gives the join its rows. Closed-world evidence is mostly one value, so the
scan compares eight atoms at a time.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray

from mlncla.grounding.program import AtomLiteral
from mlncla.model.atom_index import AtomIndex

__all__ = ["AtomSets", "Columns"]

_BLOCK = 1 << 24  # elements per evidence scan block: bounds the temporary arrays
_KEEP = 1 << 22  # unsatisfying atoms kept from the counting pass (beyond: read again)
Columns = dict[int, NDArray[np.int64]]


def _pattern(lit: AtomLiteral) -> tuple[object, ...]:
    return (lit.predicate, lit.positive, lit.variables, lit.constants)


class AtomSets:
    """The ``U`` sets of literals, read from the evidence once per :func:`ground` call.

    Literals with the same predicate, sign and argument pattern share one entry (the two
    ``!Friends(x, y)`` of the smokers model are read once).
    """

    def __init__(self, values: NDArray[np.int8], index: AtomIndex) -> None:
        self._values = values
        self._index = index
        self._counts: dict[tuple[object, ...], int] = {}
        self._members: dict[tuple[object, ...], Columns] = {}
        self._found: dict[tuple[object, ...], NDArray[np.int64]] = {}

    def _view(self, lit: AtomLiteral) -> NDArray[np.int8]:
        # The literal's atoms as a view of the evidence: constants fix their axes.
        start = self._index.offsets[lit.predicate]
        shape = self._index.shapes[lit.predicate]
        block = self._values[start : start + math.prod(shape)].reshape(shape)
        selector = tuple(
            slice(None) if v >= 0 else c for v, c in zip(lit.variables, lit.constants, strict=True)
        )
        return block[selector]

    def _blocks(self, view: NDArray[np.int8]) -> Iterator[tuple[int, NDArray[np.int8]]]:
        """Flat pieces of ``view`` (C order) with their offsets, each at most ``_BLOCK``."""
        if view.flags.c_contiguous:
            flat = view.reshape(-1)
            for start in range(0, max(flat.size, 1), _BLOCK):
                yield start, flat[start : start + _BLOCK]
            return
        row = view.size // view.shape[0] if view.shape[0] else 0
        step = max(1, _BLOCK // max(1, row))
        for start in range(0, view.shape[0], step):
            yield start * row, np.ascontiguousarray(view[start : start + step]).reshape(-1)

    def _scan(self, lit: AtomLiteral) -> None:
        """Count the literal's unsatisfying atoms; keep them too while they are few (one
        pass over the evidence in the common case of a sparse ``U``)."""
        key = _pattern(lit)
        satisfying = 1 if lit.positive else 0
        view = self._view(lit)
        total = 0
        found: list[NDArray[np.int64]] | None = []
        for start, block in self._blocks(view):
            budget = _KEEP - total if found is not None else 0
            count, positions = _differing(block, satisfying, budget)
            total += count
            if found is not None and positions is not None and total <= _KEEP:
                found.append(positions + start)
            else:
                found = None
        self._counts[key] = total
        if found is not None:
            self._found[key] = np.concatenate(found) if found else np.zeros(0, np.int64)

    def unsatisfied_count(self, lit: AtomLiteral) -> int:
        """Atoms the literal names (all argument positions) that do not make it true."""
        key = _pattern(lit)
        if key not in self._counts:
            self._scan(lit)
        return self._counts[key]

    def members(self, lit: AtomLiteral) -> Columns:
        """The ``U`` set as one column of constant indices per distinct variable."""
        key = _pattern(lit)
        if key in self._members:
            return self._members[key]
        view = self._view(lit)
        if key not in self._found:
            satisfying = 1 if lit.positive else 0
            pieces = []
            for start, block in self._blocks(view):
                _, positions = _differing(block, satisfying, block.size)
                assert positions is not None
                pieces.append(positions + start)
            self._found[key] = np.concatenate(pieces)
        flat = self._found.pop(key)
        axes = [np.asarray(a, dtype=np.int64) for a in np.unravel_index(flat, view.shape)]
        names = [v for v in lit.variables if v >= 0]
        keep = np.ones(len(flat), dtype=bool)
        first: dict[int, int] = {}
        for axis, var in enumerate(names):
            if var in first:  # a repeated variable: the two arguments must agree
                keep &= axes[axis] == axes[first[var]]
            else:
                first[var] = axis
        self._members[key] = {var: axes[axis][keep] for var, axis in first.items()}
        return self._members[key]


def _differing(
    block: NDArray[np.int8], value: int, limit: int
) -> tuple[int, NDArray[np.int64] | None]:
    """How many positions of a flat evidence block do not hold ``value``, and which (None
    when there are more than ``limit``: the caller only needs the count).

    Closed-world evidence is mostly one value, so the block is first compared eight atoms
    at a time as 64-bit words; only the words that differ are looked at byte by byte.
    """
    whole = len(block) // 8 * 8
    pattern = np.uint64(0x0101010101010101 * (value & 0xFF))
    words = np.ascontiguousarray(block[:whole]).view(np.uint64)
    hot = np.flatnonzero(words != pattern)
    if len(hot) * 4 > len(words):  # dense: a plain byte comparison is as fast
        mask = block != value
        count = int(np.count_nonzero(mask))
        return count, np.flatnonzero(mask).astype(np.int64) if count <= limit else None
    candidates = (hot[:, None] * 8 + np.arange(8)).reshape(-1)
    tail = np.arange(whole, len(block), dtype=np.int64)
    candidates = np.concatenate((candidates, tail)).astype(np.int64)
    selected: NDArray[np.int64] = candidates[block[candidates] != value]
    return len(selected), selected if len(selected) <= limit else None
