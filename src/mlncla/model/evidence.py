"""Evidence: databases of ground literals, and their int8 truth arrays over all ground atoms.

Ground atom ids are ``offset[predicate] + ravel_multi_index(args, domain sizes)``; a world or
an evidence state is one int8 array over those ids, with 1 = true, 0 = false, -1 = unknown.

World assumption (Alchemy's): a predicate that occurs in any evidence database is closed
world (atoms not listed are false) unless it is a query predicate or declared open; every
other predicate is open (unlisted atoms unknown). ``?P(A)`` marks one atom unknown. A
predicate with a ``!`` block (not a function) is closed only when asked
(``closed_world``): otherwise a block with a listed true atom is settled and one without
stays unknown (functional).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from mlncla.errors import (
    BlockConstraintError,
    ContradictoryEvidenceError,
    DeclarationError,
    SemanticError,
    SourceSpan,
)
from mlncla.model.atom_index import AtomIndex
from mlncla.model.limits import MAX_GROUND_ATOMS, check_atom_table
from mlncla.model.signature import Signature
from mlncla.model.typing import check_atom_signature, undeclared_predicate
from mlncla.options import sequence

__all__ = [
    "MAX_GROUND_ATOMS",
    "AtomIndex",
    "Database",
    "Evidence",
    "GroundLiteral",
    "Truth",
    "check_atom_table",
    "extend_signature",
]


class Truth(IntEnum):
    """The truth value of a ground atom, as stored in evidence arrays (``int8``): 1 true,
    0 false, -1 unknown.
    """

    FALSE = 0
    TRUE = 1
    UNKNOWN = -1


@dataclass(frozen=True, slots=True)
class GroundLiteral:
    """``P(A, B)`` (true), ``!P(A, B)`` (false) or ``?P(A, B)`` (unknown).

    ``function`` marks a function value as Alchemy writes it, ``Kitchen = locOf(R2)``: the
    atom ``locOf(Kitchen, R2)`` of the function's predicate (the result comes first).
    """

    predicate: str
    args: tuple[str, ...]
    truth: Truth = Truth.TRUE
    span: SourceSpan | None = field(default=None, compare=False, repr=False)
    function: bool = False


@dataclass(frozen=True, slots=True)
class Database:
    """The literals of one evidence file, in file order."""

    literals: tuple[GroundLiteral, ...] = ()
    source: str | None = field(default=None, compare=False)

    def __len__(self) -> int:
        return len(self.literals)

    def __repr__(self) -> str:
        where = f" from {self.source}" if self.source else ""
        return (
            f"Database({len(self.literals):,} literals of {len(self.predicates())} "
            f"predicates{where})"
        )

    def predicates(self) -> tuple[str, ...]:
        """The predicates the literals mention, in order of first appearance."""
        return tuple(dict.fromkeys(lit.predicate for lit in self.literals))


def extend_signature(signature: Signature, databases: Iterable[Database]) -> Signature:
    """Check every literal's predicate and arity; add the constants the databases bring.

    As in Alchemy, a constant in a database that its type does not list joins the type,
    also when the model declared the type (``person = {Anna}``, or ``person = {}``).

    Raises
    ------
    UndeclaredPredicateError, ArityError, DeclarationError
    """
    additions: dict[str, dict[str, None]] = {}
    for database in databases:
        for lit in database.literals:
            check_atom_signature(lit.predicate, len(lit.args), signature, lit.span)
            decl = signature.predicate(lit.predicate)
            if lit.function and not decl.function:
                raise DeclarationError(
                    f"'{lit.args[0]} = {lit.predicate}(...)' gives a function value, but "
                    f"'{lit.predicate}' is declared as a predicate",
                    span=lit.span,
                    hint=f"write the atom '{lit.predicate}({', '.join(lit.args)})', or declare "
                    f"the function as 'returntype {lit.predicate}(argtype, ...)'",
                )
            for constant, domain in zip(lit.args, decl.domains, strict=True):
                if constant not in signature.constant_index(domain):
                    additions.setdefault(domain, {})[constant] = None
    return signature.with_constants({d: list(c) for d, c in additions.items()})


class Evidence:
    """Truth values of every ground atom: int8, 1 true / 0 false / -1 unknown.

    Build one with :meth:`from_databases`. ``signature`` includes the constants the
    databases brought into open domains.
    """

    __slots__ = ("closed_world", "databases", "index", "open_world", "query", "values")

    def __init__(
        self,
        index: AtomIndex,
        values: NDArray[np.int8],
        *,
        closed_world: frozenset[str],
        query: frozenset[str],
        databases: tuple[Database, ...] = (),
        open_world: frozenset[str] = frozenset(),
    ) -> None:
        if values.shape != (index.size,):
            raise ValueError(f"values has shape {values.shape}, expected ({index.size},)")
        values = values.astype(np.int8, copy=True)
        values.setflags(write=False)
        self.index = index
        self.values = values
        self.closed_world = closed_world
        self.query = query
        self.databases = databases
        self.open_world = open_world  # predicates declared open although in the evidence

    @property
    def signature(self) -> Signature:
        """The signature the atom ids refer to (that of ``index``)."""
        return self.index.signature

    @classmethod
    def from_databases(
        cls,
        signature: Signature,
        databases: Sequence[Database] = (),
        *,
        query: Iterable[str] = (),
        open_world: Iterable[str] = (),
        closed_world: Iterable[str] = (),
        max_atoms: int = MAX_GROUND_ATOMS,
    ) -> Evidence:
        """Validate the databases against ``signature`` and build the truth array.

        Parameters
        ----------
        query
            Query predicates: always open world (listed atoms stay fixed).
        open_world, closed_world
            Per-predicate overrides of the default world assumption.
        max_atoms
            Refuse to build a truth array of more ground atoms than this (checked before
            anything is allocated; see :func:`check_atom_table`).

        Raises
        ------
        GroundingLimitError
            The signature has more than ``max_atoms`` ground atoms.
        UndeclaredPredicateError, ArityError, DeclarationError
            A literal does not fit the declarations.
        ContradictoryEvidenceError
            One atom is given two different truth values.
        BlockConstraintError
            A ``!`` block has two true atoms.
        """
        query_set = frozenset(sequence(query, "query", of="predicate names"))
        open_set = frozenset(sequence(open_world, "open_world", of="predicate names"))
        closed_set = frozenset(sequence(closed_world, "closed_world", of="predicate names"))
        databases = (
            [databases]
            if isinstance(databases, Database)
            else sequence(databases, "databases", of="databases")
        )
        for name in query_set | open_set | closed_set:
            if not signature.has_predicate(name):
                raise undeclared_predicate(name, signature, None)
        both = open_set & closed_set
        if both:
            raise SemanticError(
                f"predicates both open and closed world: {', '.join(sorted(both))}",
                hint="give each predicate one assumption",
            )
        signature = extend_signature(signature, databases)
        index = AtomIndex(signature)
        check_atom_table(index, max_atoms)

        in_evidence = {lit.predicate for db in databases for lit in db.literals}
        # A '!' predicate is not closed by default: a block the evidence gives a value
        # is settled when grounding (its other atoms false), one it gives none stays
        # unknown, averaged over its values (a property not observed, not absent). A
        # function in the evidence stays closed world, as Alchemy's.
        closed = frozenset(
            p.name
            for p in signature.predicates
            if p.name in closed_set
            or (
                p.name in in_evidence
                and p.name not in query_set
                and p.name not in open_set
                and (p.block is None or p.function)
            )
        )
        values = np.full(index.size, Truth.UNKNOWN, dtype=np.int8)
        for name in closed:
            span = index.span_of(name)
            values[span.start : span.stop] = Truth.FALSE

        first: dict[int, GroundLiteral] = {}
        for db in databases:
            for lit in db.literals:
                atom_id = index.atom_id(lit.predicate, lit.args)
                earlier = first.get(atom_id)
                if earlier is not None and earlier.truth != lit.truth:
                    raise _contradiction(earlier, lit)
                first.setdefault(atom_id, lit)
                values[atom_id] = lit.truth
        _check_blocks(signature, first)
        return cls(
            index,
            values,
            closed_world=closed,
            query=query_set,
            databases=tuple(databases),
            open_world=open_set,
        )

    def rebuilt(
        self, signature: Signature, query: Iterable[str] = (), max_atoms: int = MAX_GROUND_ATOMS
    ) -> Evidence:
        """The same databases and world settings over ``signature``, with ``query`` added
        to the query predicates (which are open world); ``max_atoms`` as in
        :meth:`from_databases`.

        >>> from mlncla.model.signature import Domain, PredicateDecl
        >>> sig = Signature((Domain("p", ("A",)),), (PredicateDecl("F", ("p",)),
        ...                  PredicateDecl("C", ("p",))))
        >>> db = Database((GroundLiteral("F", ("A",)),))
        >>> ev = Evidence.from_databases(sig, [db], open_world=["F"])
        >>> sorted(ev.rebuilt(sig, ["C"]).open_world), sorted(ev.rebuilt(sig, ["C"]).query)
        (['F'], ['C'])
        """
        wanted = self.query | frozenset(query)
        return Evidence.from_databases(
            signature,
            self.databases,
            query=wanted,
            open_world=self.open_world - wanted,
            closed_world=self.closed_world - wanted,
            max_atoms=max_atoms,
        )

    def counts(self, predicate: str) -> dict[str, int]:
        """How many of the predicate's ground atoms are true, false and unknown."""
        span = self.index.span_of(predicate)
        part = self.values[span.start : span.stop]
        return {
            "true": int(np.count_nonzero(part == Truth.TRUE)),
            "false": int(np.count_nonzero(part == Truth.FALSE)),
            "unknown": int(np.count_nonzero(part == Truth.UNKNOWN)),
        }


def _describe(lit: GroundLiteral) -> str:
    mark = {Truth.TRUE: "", Truth.FALSE: "!", Truth.UNKNOWN: "?"}[lit.truth]
    return f"{mark}{lit.predicate}({','.join(lit.args)})"


def _contradiction(earlier: GroundLiteral, later: GroundLiteral) -> ContradictoryEvidenceError:
    where = f" at {earlier.span}" if earlier.span is not None else ""
    return ContradictoryEvidenceError(
        f"'{_describe(later)}' contradicts '{_describe(earlier)}'{where}",
        span=later.span,
        hint="give each ground atom one truth value; remove one of the two lines",
    )


def _check_blocks(signature: Signature, listed: dict[int, GroundLiteral]) -> None:
    seen: dict[tuple[str, tuple[str, ...]], GroundLiteral] = {}
    for lit in listed.values():
        if lit.truth != Truth.TRUE:
            continue
        decl = signature.predicate(lit.predicate)
        if decl.block is None:
            continue
        rest = lit.args[: decl.block] + lit.args[decl.block + 1 :]
        other = seen.setdefault((lit.predicate, rest), lit)
        if other is not lit:
            where = f" (at {other.span})" if other.span is not None else ""
            raise BlockConstraintError(
                f"'{_describe(lit)}' and '{_describe(other)}'{where} are both true, but "
                f"argument {decl.block + 1} of {decl.name} is marked '!' (exactly one true)",
                span=lit.span,
                hint="keep one of them true, or remove the '!' from the declaration",
            )
