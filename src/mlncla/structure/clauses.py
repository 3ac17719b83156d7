"""Clauses as structure search sees them: literals over variables, constants and slots.

A clause is a disjunction of literals ``[!]P(t1, ..., tn)`` whose terms are

* variables ``Var(i)``, typed by the argument positions they fill;
* constants ``Const(name)``;
* slots ``Slot(i)``: a slot stands for *each* constant of its (declared, finite) domain, so
  one clause with slots is a family of clauses, written like a ``+`` template
  (``!IsA(o, +c) v HasAffordance(o, +a)`` is 330 clauses), grounded and scored at once.

Two clauses that differ only in the order of their literals or the numbering of their
variables (and slots) are the same clause: :meth:`Clause.canonical` picks one
representative -- literals sorted by a key that ignores variable numbers, ties broken by
trying every order of the tied literals and keeping the smallest renumbered form.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import dataclass, field
from math import factorial, prod

from mlncla.logic import analysis
from mlncla.logic.formula import Atom, Constant, Formula, Not, Or, Variable
from mlncla.logic.transform import has_quantifiers, to_cnf
from mlncla.model.signature import Signature
from mlncla.syntax.printer import format_formula

__all__ = ["Clause", "ClauseLiteral", "Const", "Slot", "Var", "expansions"]


@dataclass(frozen=True, slots=True)
class Var:
    """A clause's variable, numbered by ``index`` (within its clause)."""

    index: int


@dataclass(frozen=True, slots=True)
class Const:
    """A constant in a clause, by name."""

    name: str


@dataclass(frozen=True, slots=True)
class Slot:
    """A ``+`` variable of a clause, numbered by ``index``: expanded to one clause per constant."""

    index: int


ClauseTerm = Var | Const | Slot
# Tie-breaking orders canonical() tries (7!); beyond (8 literals of one shape) it gives
# up and returns a deterministic but order-dependent form, which only weakens dedup.
_MAX_ORDERS = 5040


def _term_key(term: ClauseTerm) -> tuple[str, int | str]:
    match term:
        case Var(i):
            return ("v", i)
        case Const(name):
            return ("c", name)
        case Slot(i):
            return ("s", i)


@dataclass(frozen=True, slots=True)
class ClauseLiteral:
    """An atom over clause terms, ``positive`` or negated."""

    positive: bool
    predicate: str
    args: tuple[ClauseTerm, ...]

    def negated(self) -> ClauseLiteral:
        """The same atom with the opposite sign."""
        return ClauseLiteral(not self.positive, self.predicate, self.args)

    def atom_key(self) -> tuple[str, tuple[tuple[str, int | str], ...]]:
        """A hashable key of the literal's atom (predicate and terms), sign left out."""
        return (self.predicate, tuple(_term_key(t) for t in self.args))

    def _shape(self) -> tuple[str, bool, tuple[tuple[str, ...], ...]]:
        # Everything but the variable and slot numbers: the sort key of canonical().
        args = tuple(
            ("c", t.name) if isinstance(t, Const) else (type(t).__name__,) for t in self.args
        )
        return (self.predicate, not self.positive, args)


@dataclass(frozen=True, slots=True, eq=True)
class Clause:
    """A disjunction of literals; build canonical ones with :meth:`canonical`.

    >>> x, y = Var(0), Var(1)
    >>> c = Clause((ClauseLiteral(True, "B", (y,)), ClauseLiteral(False, "R", (x, y)),
    ...             ClauseLiteral(False, "A", (x,))))
    >>> c.canonical() == Clause((ClauseLiteral(False, "A", (y,)),
    ...     ClauseLiteral(True, "B", (x,)), ClauseLiteral(False, "R", (y, x)))).canonical()
    True
    """

    literals: tuple[ClauseLiteral, ...]
    _hash: int = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # Clauses are dictionary keys in every search step: hash them once.
        object.__setattr__(self, "_hash", hash(self.literals))

    def __hash__(self) -> int:
        return self._hash

    def __len__(self) -> int:
        return len(self.literals)

    # -- terms ---------------------------------------------------------------------------
    def variables(self) -> tuple[int, ...]:
        """The indices of the clause's variables, in order of first appearance."""
        return tuple(
            dict.fromkeys(t.index for lit in self.literals for t in lit.args if isinstance(t, Var))
        )

    def slots(self) -> tuple[int, ...]:
        """The indices of the clause's ``+`` slots, in order of first appearance."""
        return tuple(
            dict.fromkeys(t.index for lit in self.literals for t in lit.args if isinstance(t, Slot))
        )

    def term_domains(self, signature: Signature) -> dict[ClauseTerm, str]:
        """Domain of every variable and slot, from the predicate declarations."""
        domains: dict[ClauseTerm, str] = {}
        for lit in self.literals:
            for term, domain in zip(
                lit.args, signature.predicate(lit.predicate).domains, strict=True
            ):
                if not isinstance(term, Const):
                    domains.setdefault(term, domain)
        return domains

    def family_size(self, signature: Signature) -> int:
        """How many clauses the slots expand to (1 without slots)."""
        domains = self.term_domains(signature)
        return prod(len(signature.domain(domains[Slot(i)])) for i in self.slots())

    # -- checks --------------------------------------------------------------------------
    def is_proper(self) -> bool:
        """No literal twice and no literal with its negation (slots never coincide here)."""
        seen: dict[object, bool] = {}
        for lit in self.literals:
            key = lit.atom_key()
            if key in seen:
                return False
            seen[key] = lit.positive
        return True

    def is_connected(self) -> bool:
        """Every literal is linked to every other through shared variables."""
        variables = [{t for t in lit.args if isinstance(t, Var)} for lit in self.literals]
        linked = [i for i, v in enumerate(variables) if v]  # ground literals link to all
        if len(linked) <= 1:
            return True
        reached, frontier = {linked[0]}, [linked[0]]
        while frontier:
            i = frontier.pop()
            for j, other in enumerate(variables):
                if j not in reached and variables[i] & other:
                    reached.add(j)
                    frontier.append(j)
        return len(reached) == len(linked)

    def subsumes(self, other: Clause) -> bool:
        """Whether a substitution of this clause's variables makes it a subset of
        ``other`` (theta-subsumption; it then implies ``other``).

        >>> a, r, b = "A", "R", "B"
        >>> planted = Clause((ClauseLiteral(False, a, (Var(0),)),
        ...     ClauseLiteral(False, r, (Var(0), Var(1))), ClauseLiteral(True, b, (Var(1),))))
        >>> longer = Clause((*planted.literals, ClauseLiteral(False, r, (Var(0), Var(2)))))
        >>> planted.subsumes(longer), longer.subsumes(planted)
        (True, True)
        """

        def match(i: int, theta: dict[int, ClauseTerm]) -> bool:
            if i == len(self.literals):
                return True
            lit = self.literals[i]
            for target in other.literals:
                if target.positive != lit.positive or target.predicate != lit.predicate:
                    continue
                extended = dict(theta)
                if all(
                    _bind(extended, mine, theirs)
                    for mine, theirs in zip(lit.args, target.args, strict=True)
                ) and match(i + 1, extended):
                    return True
            return False

        return match(0, {})

    def equivalent(self, other: Clause) -> bool:
        """Each subsumes the other (so they are logically equivalent)."""
        return self.subsumes(other) and other.subsumes(self)

    # -- canonical form ------------------------------------------------------------------
    def canonical(self) -> Clause:
        """The representative of this clause up to literal order and renumbering."""
        keyed = sorted(((lit._shape(), lit) for lit in self.literals), key=lambda p: p[0])
        shaped = [lit for _, lit in keyed]
        groups: list[list[ClauseLiteral]] = []
        previous: object = None
        for shape, lit in keyed:
            if groups and shape == previous:
                groups[-1].append(lit)
            else:
                groups.append([lit])
            previous = shape
        if len(groups) == len(shaped) or prod(factorial(len(g)) for g in groups) > _MAX_ORDERS:
            return _renumber(shaped)
        best: Clause | None = None
        best_key: tuple[object, ...] | None = None
        for choice in itertools.product(*(itertools.permutations(g) for g in groups)):
            candidate = _renumber([lit for group in choice for lit in group])
            key = candidate._key()
            if best_key is None or key < best_key:
                best, best_key = candidate, key
        assert best is not None
        return best

    def _key(self) -> tuple[object, ...]:
        return tuple((lit.predicate, lit.positive, lit.atom_key()[1]) for lit in self.literals)

    # -- families ------------------------------------------------------------------------
    def bind(self, values: dict[int, str]) -> Clause:
        """Replace slots by constants (``values`` maps slot index to constant)."""

        def term(t: ClauseTerm) -> ClauseTerm:
            return Const(values[t.index]) if isinstance(t, Slot) and t.index in values else t

        return Clause(
            tuple(
                ClauseLiteral(lit.positive, lit.predicate, tuple(term(t) for t in lit.args))
                for lit in self.literals
            )
        )

    # -- conversion ----------------------------------------------------------------------
    def term_names(self, signature: Signature) -> dict[ClauseTerm, str]:
        """Variable names for the formula: the domain's initial, numbered when taken."""
        domains = self.term_domains(signature)
        names: dict[ClauseTerm, str] = {}
        taken: set[str] = set()
        for term in sorted(domains, key=_name_order):
            stem = domains[term][0].lower() if domains[term][:1].isalpha() else "v"
            name, n = stem, 1
            while name in taken:
                n += 1
                name = f"{stem}{n}"
            taken.add(name)
            names[term] = name
        return names

    def to_formula(self, signature: Signature) -> tuple[Formula, tuple[tuple[str, str], ...]]:
        """The clause as a formula (negative literals first; slots as ``+`` variables),
        with the domain of every variable; variables are named after their domains."""
        domains = self.term_domains(signature)
        names = self.term_names(signature)

        def formula_term(t: ClauseTerm) -> Variable | Constant:
            if isinstance(t, Const):
                return Constant(t.name)
            return Variable(names[t], plus=isinstance(t, Slot))

        ordered = sorted(self.literals, key=lambda lit: lit.positive)
        parts: list[Formula] = []
        for lit in ordered:
            atom = Atom(lit.predicate, tuple(formula_term(t) for t in lit.args))
            parts.append(atom if lit.positive else Not(atom))
        formula = parts[0] if len(parts) == 1 else Or(tuple(parts))
        variable_domains = tuple((names[t], domains[t]) for t in sorted(domains, key=_name_order))
        return formula, variable_domains

    def format(self, signature: Signature) -> str:
        """The clause as formula text: the formula of :meth:`to_formula`, printed."""
        return format_formula(self.to_formula(signature)[0])

    @staticmethod
    def from_formula(formula: Formula) -> Clause | None:
        """The clause a formula is, if its CNF is one clause of predicate literals.

        ``+`` variables become slots. Formulas with quantifiers, equalities or more than
        one clause give ``None`` (they stay in the MLN but are not refined).
        """
        if has_quantifiers(formula):
            return None
        cnf = to_cnf(formula)
        if len(cnf) != 1 or not cnf[0]:
            return None
        plus = set(analysis.plus_variables(formula))
        numbers: dict[str, int] = {}
        literals = []
        for literal in cnf[0]:
            if not isinstance(literal.atom, Atom):
                return None
            args: list[ClauseTerm] = []
            for t in literal.atom.args:
                if isinstance(t, Constant):
                    args.append(Const(t.name))
                    continue
                index = numbers.setdefault(t.name, len(numbers))
                args.append(Slot(index) if t.name in plus else Var(index))
            literals.append(ClauseLiteral(literal.positive, literal.atom.predicate, tuple(args)))
        return Clause(tuple(literals))


def _bind(theta: dict[int, ClauseTerm], mine: ClauseTerm, theirs: ClauseTerm) -> bool:
    if isinstance(mine, Var):
        bound = theta.setdefault(mine.index, theirs)
        return bound == theirs
    return mine == theirs


def _name_order(term: ClauseTerm) -> tuple[bool, tuple[str, int | str]]:
    return (isinstance(term, Slot), _term_key(term))


def _renumber(literals: list[ClauseLiteral]) -> Clause:
    variables: dict[int, int] = {}
    slots: dict[int, int] = {}

    def term(t: ClauseTerm) -> ClauseTerm:
        if isinstance(t, Var):
            return Var(variables.setdefault(t.index, len(variables)))
        if isinstance(t, Slot):
            return Slot(slots.setdefault(t.index, len(slots)))
        return t

    return Clause(
        tuple(
            ClauseLiteral(lit.positive, lit.predicate, tuple(term(t) for t in lit.args))
            for lit in literals
        )
    )


def expansions(clause: Clause, signature: Signature) -> Iterator[tuple[dict[int, str], Clause]]:
    """Every binding of the slots to constants, with the clause it gives, row-major."""
    domains = clause.term_domains(signature)
    slots = sorted(clause.slots())
    pools = [signature.domain(domains[Slot(i)]).constants for i in slots]
    for combo in itertools.product(*pools):
        values = dict(zip(slots, combo, strict=True))
        yield values, clause.bind(values)
