"""Dense ids of ground atoms: predicate by predicate, row-major over the domains."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from mlncla.model.signature import Signature
from mlncla.numeric import unique_integers

__all__ = ["AtomIndex"]


class AtomIndex:
    """Maps ground atoms to dense ids and back, for one signature.

    >>> from mlncla.model.signature import Domain, PredicateDecl
    >>> sig = Signature((Domain("p", ("A", "B"), True),),
    ...                 (PredicateDecl("Smokes", ("p",)), PredicateDecl("Friends", ("p", "p"))))
    >>> index = AtomIndex(sig)
    >>> index.atom_id("Friends", ("B", "A")), index.atom(4)
    (4, ('Friends', ('B', 'A')))
    """

    __slots__ = ("_names", "offsets", "shapes", "signature", "size")

    def __init__(self, signature: Signature) -> None:
        self.signature = signature
        self._names = tuple(p.name for p in signature.predicates)
        self.shapes = {p.name: signature.domain_sizes(p.name) for p in signature.predicates}
        self.offsets: dict[str, int] = {}
        total = 0
        for name in self._names:
            self.offsets[name] = total
            total += math.prod(self.shapes[name])  # Python ints: exact beyond int64
        self.size = total

    def count(self, predicate: str) -> int:
        """The number of ground atoms of ``predicate``: the product of its domain sizes."""
        return math.prod(self.shapes[predicate])

    def span_of(self, predicate: str) -> range:
        """The range of ground atom ids of ``predicate``."""
        start = self.offsets[predicate]
        return range(start, start + self.count(predicate))

    def atom_id(self, predicate: str, args: Sequence[str]) -> int:
        """The ground atom id of ``predicate(args)``.

        Raises
        ------
        KeyError
            If the predicate is not in the signature or a constant is not in its domain.
        """
        decl = self.signature.predicate(predicate)
        positions = [
            self.signature.constant_index(domain)[c]
            for c, domain in zip(args, decl.domains, strict=True)
        ]
        local = int(np.ravel_multi_index(positions, self.shapes[predicate])) if positions else 0
        return self.offsets[predicate] + local

    def atom(self, atom_id: int) -> tuple[str, tuple[str, ...]]:
        """The predicate and constants of a ground atom id."""
        if not 0 <= atom_id < self.size:
            raise IndexError(f"atom id {atom_id} outside 0..{self.size - 1}")
        for name in reversed(self._names):
            if atom_id >= self.offsets[name] and self.count(name) > 0:
                break
        local = atom_id - self.offsets[name]
        decl = self.signature.predicate(name)
        positions = np.unravel_index(local, self.shapes[name]) if decl.domains else ()
        args = tuple(
            self.signature.domain(d).constants[int(i)]
            for d, i in zip(decl.domains, positions, strict=True)
        )
        return name, args

    def format_atom(self, atom_id: int) -> str:
        """The atom of ``atom_id`` written as ``Friends(Anna,Bob)`` (no spaces)."""
        name, args = self.atom(atom_id)
        return f"{name}({','.join(args)})"

    def format_atoms(self, atom_ids: NDArray[np.int64]) -> list[str]:
        """``format_atom`` of many ids at once (one index computation per predicate).

        >>> from mlncla.model.signature import Domain, PredicateDecl
        >>> sig = Signature((Domain("p", ("A", "B"), True),),
        ...                 (PredicateDecl("Smokes", ("p",)), PredicateDecl("Friends", ("p", "p"))))
        >>> AtomIndex(sig).format_atoms(np.array([4, 1, 0]))
        ['Friends(B,A)', 'Smokes(B)', 'Smokes(A)']
        """
        ids = np.asarray(atom_ids, dtype=np.int64)
        if len(ids) and (ids.min() < 0 or ids.max() >= self.size):
            raise IndexError(f"atom ids outside 0..{self.size - 1}")
        out: list[str] = [""] * len(ids)
        starts = np.array([self.offsets[n] for n in self._names], dtype=np.int64)
        owner = np.searchsorted(starts, ids, side="right") - 1
        for k in unique_integers(owner).tolist():
            name = self._names[k]
            rows = np.flatnonzero(owner == k)
            decl = self.signature.predicate(name)
            if not decl.domains:
                for r in rows.tolist():
                    out[r] = f"{name}()"
                continue
            positions = np.unravel_index(ids[rows] - starts[k], self.shapes[name])
            constants = [self.signature.domain(d).constants for d in decl.domains]
            columns = [
                [pool[i] for i in p.tolist()] for pool, p in zip(constants, positions, strict=True)
            ]
            for r, args in zip(rows.tolist(), zip(*columns, strict=True), strict=True):
                out[r] = f"{name}({','.join(args)})"
        return out
