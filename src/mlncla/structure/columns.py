"""Delta columns of candidate clauses, computed once and cached.

The weighted pseudo-log-likelihood sees a formula only through its column of the Delta
matrix (``learning.pll``): Delta[l, i] = n_i(x with atom l flipped) - n_i(x), one row per
modelled atom of the training worlds. A candidate clause adds one column, so scoring it
never regrounds the network: only the candidate is grounded, against the fully observed
worlds. For a single clause in a fully observed world the column has a closed form
(:func:`clause_deltas`), computed for all groundings at once; a clause family (a clause
with slots) is one pass, its slots being binding dimensions like its variables. The
general construction, ``learning.pll.flip_deltas``, is the reference it is tested against.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from math import prod

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csc_matrix

from mlncla.model.evidence import Evidence
from mlncla.structure.clauses import Clause, ClauseTerm, Const, Slot, Var, expansions

__all__ = ["ColumnCache", "RowLayout", "clause_deltas", "row_layout"]


@dataclass(frozen=True, eq=False)
class RowLayout:
    """Which atom of which world each Delta row is (as ``PseudoLikelihood.from_worlds``)."""

    row_of_atom: tuple[NDArray[np.int64], ...]  # per world: row, or -1 if not modelled
    atom_weight: NDArray[np.float64]

    @property
    def size(self) -> int:
        """The number of Delta rows (modelled atoms over all worlds)."""
        return len(self.atom_weight)


def row_layout(
    worlds: Sequence[Evidence],
    predicates: Sequence[str],
    pinned: Sequence[NDArray[np.bool_]],
    weighting: str,
) -> RowLayout:
    """Rows: every atom of ``predicates`` not pinned by a hard formula, world after world;
    with ``weighting="predicate"`` each predicate's atoms share a total weight of 1."""
    maps, weights = [], []
    offset = 0
    for world, fixed in zip(worlds, pinned, strict=True):
        index = world.index
        keep = np.zeros(index.size, dtype=bool)
        per_atom = np.zeros(index.size)
        for name in predicates:
            span = index.span_of(name)
            keep[span.start : span.stop] = True
            count = index.count(name)
            per_atom[span.start : span.stop] = (
                1.0 / count if weighting == "predicate" and count else 1.0
            )
        keep &= ~fixed
        rows = np.flatnonzero(keep)
        row_of_atom = np.full(index.size, -1, dtype=np.int64)
        row_of_atom[rows] = offset + np.arange(len(rows))
        offset += len(rows)
        maps.append(row_of_atom)
        weights.append(per_atom[rows])
    return RowLayout(tuple(maps), np.concatenate(weights) if weights else np.zeros(0))


class ColumnCache:
    """Delta columns of concrete clauses, by canonical clause; families grounded once."""

    def __init__(self, worlds: Sequence[Evidence], layout: RowLayout) -> None:
        self._worlds = list(worlds)
        self._signature = worlds[0].signature
        self._layout = layout
        self._ids: dict[Clause, int] = {}
        self._clauses: list[Clause] = []
        self._rows: list[NDArray[np.int64]] = []
        self._values: list[NDArray[np.float64]] = []
        self._families: dict[Clause, NDArray[np.int64]] = {}
        self._all: csc_matrix | None = None
        self._lengths = np.zeros(0, dtype=np.int64)
        self.grounded = 0

    def __len__(self) -> int:
        return len(self._clauses)

    def clause(self, column: int) -> Clause:
        """The clause whose Delta column is ``column``."""
        return self._clauses[column]

    def column(self, column: int) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """Rows (sorted) and values of one column."""
        return self._rows[column], self._values[column]

    def groundings(self, clause: Clause) -> int:
        """Bindings of the clause's variables and slots, summed over the worlds."""
        terms = clause.term_domains(self._signature)
        return sum(
            prod(len(world.signature.domain(d)) for d in terms.values()) for world in self._worlds
        )

    def family(self, clause: Clause) -> NDArray[np.int64]:
        """Column ids of every proper clause of the family (the clause itself if no slots)."""
        key = clause.canonical()
        known = self._families.get(key)
        if known is not None:
            return known
        # Binding the slots of a canonical family whose literals differ in predicate or
        # sign keeps it canonical (its literal order and numbering do not depend on the
        # constants); otherwise each clause is put in canonical form.
        settled = len({(lit.predicate, lit.positive) for lit in key.literals}) == len(key)
        members = [
            (k, concrete if settled else concrete.canonical())
            for k, (_, concrete) in enumerate(expansions(key, self._signature))
            if concrete.is_proper()
        ]
        missing = [(k, c) for k, c in members if c not in self._ids]
        if missing:
            self._ground(key, missing)
        ids = np.array([self._ids[c] for _, c in members], dtype=np.int64)
        self._families[key] = ids
        return ids

    def lengths(self) -> NDArray[np.int64]:
        """Number of literals of every column's clause."""
        if len(self._lengths) != len(self._clauses):
            self._lengths = np.array([len(c) for c in self._clauses], dtype=np.int64)
        return self._lengths

    def find(self, clause: Clause) -> int | None:
        """The column id of a concrete canonical clause, if it has been computed."""
        return self._ids.get(clause)

    def _ground(self, family: Clause, members: list[tuple[int, Clause]]) -> None:
        """Columns of the members (numbered as :func:`expansions` lists them)."""
        parts = [
            clause_deltas(family, world, row_of_atom)
            for world, row_of_atom in zip(self._worlds, self._layout.row_of_atom, strict=True)
        ]
        self.grounded += 1
        n_members = family.family_size(self._signature)
        member = np.concatenate([p[0] for p in parts])
        row = np.concatenate([p[1] for p in parts])
        delta = np.concatenate([p[2] for p in parts])
        if n_members * self._layout.size <= _DENSE_CELLS:
            dense = np.bincount(
                member * self._layout.size + row,
                weights=delta,
                minlength=n_members * self._layout.size,
            ).reshape(n_members, self._layout.size)
            hit_member, hit_row = np.nonzero(dense)
            matrix = csc_matrix(
                (
                    dense[hit_member, hit_row],
                    hit_row,
                    np.searchsorted(hit_member, np.arange(n_members + 1)),
                ),
                shape=(self._layout.size, n_members),
            )
        else:
            matrix = csc_matrix((delta, (row, member)), shape=(self._layout.size, n_members))
            matrix.sum_duplicates()
        for j, concrete in members:
            if concrete in self._ids:
                continue
            start, stop = matrix.indptr[j], matrix.indptr[j + 1]
            nonzero = matrix.data[start:stop] != 0
            self._ids[concrete] = len(self._clauses)
            self._clauses.append(concrete)
            self._rows.append(matrix.indices[start:stop][nonzero].astype(np.int64))
            self._values.append(matrix.data[start:stop][nonzero].astype(np.float64))

    def matrix(self, columns: NDArray[np.int64] | None = None) -> csc_matrix:
        """The columns (default: all) as one rows x len(columns) CSC matrix."""
        if self._all is None or self._all.shape[1] != len(self._clauses):
            lengths = np.array([len(r) for r in self._rows], dtype=np.int64)
            indptr = np.concatenate(([0], np.cumsum(lengths))).astype(np.int64)
            indices = np.concatenate(self._rows) if self._rows else np.zeros(0, np.int64)
            data = np.concatenate(self._values) if self._values else np.zeros(0)
            self._all = csc_matrix(
                (data, indices, indptr), shape=(self._layout.size, len(self._clauses))
            )
        if columns is None:
            return self._all
        return self._all[:, columns]


_CHUNK_LITERALS = 4_000_000
_DENSE_CELLS = 8_000_000  # families x rows accumulated densely up to this size


def clause_deltas(
    clause: Clause, world: Evidence, row_of_atom: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """(member, row, delta) of a clause family in one fully observed world.

    ``member`` numbers the family's clauses row-major over the slots (as
    :func:`~mlncla.structure.clauses.expansions`). For one grounding, with T the number of
    distinct atoms whose literals are true: flipping any of its atoms makes a false
    grounding (T = 0) true, +1; flipping the one true-making atom of a grounding with
    T = 1 makes it false, -1; nothing else changes it, and a grounding with an atom
    under both signs is always true. ``learning.pll.flip_deltas`` is the reference.
    """
    signature = world.signature
    index = world.index
    domains = clause.term_domains(signature)
    ordered = sorted(domains, key=_dimension_order)
    slots: list[ClauseTerm] = [t for t in ordered if isinstance(t, Slot)]
    # Slots last: a grounding's member of the family is its slot part, row-major.
    dimensions: list[ClauseTerm] = [t for t in ordered if not isinstance(t, Slot)]
    dimensions += slots
    sizes = [len(signature.domain(domains[t])) for t in dimensions]
    position = {t: k for k, t in enumerate(dimensions)}
    literals = clause.literals
    n_lit = len(literals)
    total = prod(sizes)
    empty = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    if total == 0 or n_lit == 0:
        return empty
    members_per_binding = prod(sizes[len(sizes) - len(slots) :]) if slots else 1
    offsets = []
    for lit in literals:
        decl = signature.predicate(lit.predicate)
        shape = index.shapes[lit.predicate]
        strides = [prod(shape[k + 1 :]) for k in range(len(shape))]
        fixed = index.offsets[lit.predicate]
        parts = []
        for term, domain, stride in zip(lit.args, decl.domains, strides, strict=True):
            if isinstance(term, Const):
                fixed += stride * signature.constant_index(domain)[term.name]
            else:
                parts.append((position[term], stride))
        offsets.append((fixed, parts))
    pairs = [
        (a, b)
        for a in range(n_lit)
        for b in range(a + 1, n_lit)
        if literals[a].predicate == literals[b].predicate
    ]
    values = world.values
    chunk = max(1, _CHUNK_LITERALS // n_lit)
    out_member, out_row, out_delta = [], [], []
    for first in range(0, total, chunk):
        flat = np.arange(first, min(total, first + chunk), dtype=np.int64)
        coordinates = np.unravel_index(flat, sizes) if sizes else ()
        atoms, distinct = [], []
        count = np.zeros(len(flat), dtype=np.int8)
        always = np.zeros(len(flat), dtype=bool)
        for j, (fixed, parts) in enumerate(offsets):
            ids = np.full(len(flat), fixed, dtype=np.int64)
            for dim, stride in parts:
                ids += stride * coordinates[dim]
            atoms.append(ids)
            true = (values[ids] == 1) == literals[j].positive
            repeat = np.zeros(len(flat), dtype=bool)
            for a, b in pairs:
                if b == j:
                    same = atoms[a] == ids
                    if literals[a].positive == literals[b].positive:
                        repeat |= same
                    else:
                        always |= same
            distinct.append(~repeat)
            count += true & ~repeat
        member = flat % members_per_binding
        unsatisfied = (count == 0) & ~always
        one = (count == 1) & ~always
        for j, ids in enumerate(atoms):
            # A false grounding: every distinct atom's flip makes it true.
            hit = np.flatnonzero(unsatisfied & distinct[j])
            out_member.append(member[hit])
            out_row.append(ids[hit])
            out_delta.append(np.ones(len(hit)))
            # One true atom: its flip makes the grounding false.
            true = (values[ids] == 1) == literals[j].positive
            hit = np.flatnonzero(one & distinct[j] & true)
            out_member.append(member[hit])
            out_row.append(ids[hit])
            out_delta.append(-np.ones(len(hit)))
    member_all = np.concatenate(out_member)
    row_all = row_of_atom[np.concatenate(out_row)]
    keep = row_all >= 0
    return member_all[keep], row_all[keep], np.concatenate(out_delta)[keep]


def _dimension_order(term: ClauseTerm) -> tuple[bool, int]:
    return (isinstance(term, Slot), term.index if isinstance(term, Var | Slot) else -1)
