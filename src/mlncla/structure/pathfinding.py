"""Relational pathfinding (Richards & Mooney 1992) from a mispredicted query atom, as OSL
builds its clauses (Huynh & Mooney 2011, "Online Structure Learning for Markov Logic
Networks"), guided by mode declarations (:mod:`mlncla.structure.modes`)::

    paths <- {[]} (the empty path: the unit clause q);  C <- the + / - constants of q
    for length 1 .. max_literals - 1 (breadth first, each set of atoms once):
        extend every path by each true evidence atom a not on it whose + constants are
            all on the path and which shares a + / - constant with it
    for every path (shortest first, at most max_paths):
        clause <- the path's atoms negated, or q (true atom predicted false) / !q (false
                  atom predicted true); + / - constants -> variables, # constants kept

so ``A(x) ^ R(x, y) => B(y)`` comes from the path B(Y1) - R(X1, Y1) - A(X1). A path is
a set of atoms: found once, whatever the order its atoms were reached in. Everything is
ordered by the atoms' positions in the evidence, so the same evidence gives the same
clauses in the same order on any machine.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from mlncla.structure.clauses import Clause, ClauseLiteral, ClauseTerm, Const, Var

__all__ = ["GroundAtom", "find_clauses"]

GroundAtom = tuple[str, tuple[str, ...]]


def _linking(atom: GroundAtom, markers: Sequence[str]) -> tuple[str, ...]:
    return tuple(c for c, m in zip(atom[1], markers, strict=True) if m != "#")


def _inputs(atom: GroundAtom, markers: Sequence[str]) -> tuple[str, ...]:
    return tuple(c for c, m in zip(atom[1], markers, strict=True) if m == "+")


def _paths(
    head: GroundAtom,
    atoms: Sequence[GroundAtom],
    modes: Mapping[str, tuple[str, ...]],
    max_body: int,
    max_paths: int,
) -> list[tuple[int, ...]]:
    """Sets of atom positions connected to ``head`` under the modes, shortest first."""
    by_constant: dict[str, list[int]] = {}
    for position, atom in enumerate(atoms):
        for constant in dict.fromkeys(_linking(atom, modes[atom[0]])):
            by_constant.setdefault(constant, []).append(position)
    start = frozenset(_linking(head, modes[head[0]]))
    if not start:
        return []
    found: list[tuple[int, ...]] = []
    level: list[tuple[tuple[int, ...], frozenset[str]]] = [((), start)]
    seen: set[tuple[int, ...]] = set()
    for _ in range(max_body):
        following: list[tuple[tuple[int, ...], frozenset[str]]] = []
        for path, constants in level:
            reachable = sorted({p for c in constants for p in by_constant.get(c, ())})
            for position in reachable:
                if position in path:
                    continue
                atom = atoms[position]
                markers = modes[atom[0]]
                if not set(_inputs(atom, markers)) <= constants:
                    continue
                extended = tuple(sorted((*path, position)))
                if extended in seen:
                    continue
                seen.add(extended)
                found.append(extended)
                if len(found) >= max_paths:
                    return found
                following.append((extended, constants | frozenset(_linking(atom, markers))))
        level = following
    return found


def _clause(
    head: GroundAtom,
    truth: bool,
    body: Sequence[GroundAtom],
    modes: Mapping[str, tuple[str, ...]],
) -> Clause:
    variables: dict[str, int] = {}

    def literal(atom: GroundAtom, positive: bool) -> ClauseLiteral:
        terms: list[ClauseTerm] = []
        for constant, marker in zip(atom[1], modes[atom[0]], strict=True):
            if marker == "#":
                terms.append(Const(constant))
            else:
                terms.append(Var(variables.setdefault(constant, len(variables))))
        return ClauseLiteral(positive, atom[0], tuple(terms))

    literals = [literal(head, truth), *(literal(atom, False) for atom in body)]
    return Clause(tuple(literals)).canonical()


def find_clauses(
    head: GroundAtom,
    truth: bool,
    atoms: Sequence[GroundAtom],
    modes: Mapping[str, tuple[str, ...]],
    *,
    max_literals: int = 3,
    max_paths: int = 1000,
) -> list[Clause]:
    """The clauses of the paths from the mispredicted ``head`` (whose true value is
    ``truth``) through the true evidence ``atoms``, shortest first (the unit clause of the
    head first), each once.

    >>> from mlncla.model.signature import Domain, PredicateDecl, Signature
    >>> signature = Signature((Domain("t", ("X1", "X2", "Y1")),), (PredicateDecl("A", ("t",)),
    ...     PredicateDecl("R", ("t", "t")), PredicateDecl("B", ("t",))))
    >>> modes = {"A": ("+",), "R": ("-", "+"), "B": ("+",)}
    >>> atoms = [("R", ("X1", "Y1")), ("A", ("X1",)), ("A", ("X2",))]
    >>> [c.format(signature) for c in find_clauses(("B", ("Y1",)), True, atoms, modes)]
    ['B(t)', '!R(t2, t) v B(t)', '!A(t) v !R(t, t2) v B(t2)']
    """
    paths = [(), *_paths(head, atoms, modes, max(max_literals - 1, 0), max_paths)]
    clauses: dict[Clause, None] = {}
    for path in paths:
        clause = _clause(head, truth, [atoms[p] for p in path], modes)
        if clause.is_proper():
            clauses.setdefault(clause)
    return list(clauses)
