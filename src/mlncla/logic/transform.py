"""Formula rewriting: substitution, quantifier expansion, negation normal form and CNF.

All rewrites preserve the truth value in every world (tests check the truth tables). CNF is
computed by distribution; clauses are simplified (duplicate literals merged, tautological
clauses dropped, ground equalities evaluated), so the empty CNF ``()`` means *always true*
and a CNF holding the empty clause ``((),)`` means *always false*.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from itertools import product
from typing import TypeAlias

from mlncla.errors import FormulaSizeError
from mlncla.logic.analysis import children
from mlncla.logic.formula import (
    And,
    Atom,
    Constant,
    Equals,
    Exists,
    Forall,
    Formula,
    Iff,
    Implies,
    Not,
    Or,
    Term,
    Variable,
)

__all__ = [
    "Clause",
    "Cnf",
    "Literal",
    "expand_quantifiers",
    "has_quantifiers",
    "map_children",
    "negation_normal_form",
    "substitute",
    "to_cnf",
]


@dataclass(frozen=True, slots=True)
class Literal:
    """An atom or equality, possibly negated."""

    atom: Atom | Equals
    positive: bool = True

    def negated(self) -> Literal:
        """The same atom or equality with the opposite sign."""
        return Literal(self.atom, not self.positive)


Clause: TypeAlias = tuple[Literal, ...]
Cnf: TypeAlias = tuple[Clause, ...]


def map_children(node: Formula, visit: Callable[[Formula], Formula]) -> Formula:
    """``node`` with ``visit`` applied to each direct sub-formula, left to right (an atom
    or equality has none and is returned as it is). Rewrites handle the nodes they change
    and leave the rest of the tree walk to this.

    >>> from mlncla.logic.formula import Atom, Not, Or
    >>> f = Or((Atom("P", ()), Not(Atom("Q", ()))))
    >>> map_children(f, lambda g: Not(g)) == Or((Not(Atom("P", ())), Not(Not(Atom("Q", ())))))
    True
    """
    match node:
        case Atom() | Equals():
            return node
        case Not(operand):
            return Not(visit(operand))
        case And(operands):
            return And(tuple(visit(o) for o in operands))
        case Or(operands):
            return Or(tuple(visit(o) for o in operands))
        case Implies(left, right):
            first = visit(left)
            return Implies(first, visit(right))
        case Iff(left, right):
            first = visit(left)
            return Iff(first, visit(right))
        case Exists(names, body):
            return Exists(names, visit(body))
        case Forall(names, body):
            return Forall(names, visit(body))
    raise TypeError(f"not a formula: {node!r}")


def substitute(formula: Formula, mapping: Mapping[str, Term]) -> Formula:
    """Replace free occurrences of variables by terms (bound occurrences are untouched).

    >>> from mlncla.logic.formula import Atom, Constant, Variable
    >>> substitute(Atom("P", (Variable("x"),)), {"x": Constant("A")})
    Atom(predicate='P', args=(Constant(name='A'),))
    """

    def term(t: Term, live: Mapping[str, Term]) -> Term:
        if isinstance(t, Variable) and t.name in live:
            return live[t.name]
        return t

    def visit(node: Formula, live: Mapping[str, Term]) -> Formula:
        if not live:
            return node
        match node:
            case Atom(name, args, span):
                return Atom(name, tuple(term(a, live) for a in args), span)
            case Equals(left, right, span):
                return Equals(term(left, live), term(right, live), span)
            case Exists(names, body) | Forall(names, body):
                inner = {k: v for k, v in live.items() if k not in names}
                return type(node)(names, visit(body, inner))
        return map_children(node, lambda child: visit(child, live))

    return visit(formula, dict(mapping))


def has_quantifiers(formula: Formula) -> bool:
    """Whether ``formula`` contains an ``EXIST`` or ``FORALL`` anywhere.

    Raises
    ------
    TypeError
        If ``formula`` (or a part of it) is not a formula node.

    Examples
    --------
    >>> has_quantifiers(Exists(("x",), Atom("P", (Variable("x"),))))
    True
    >>> has_quantifiers(Not(Atom("P", (Constant("A"),))))
    False
    """
    match formula:
        case Exists() | Forall():
            return True
        case Atom() | Equals():
            return False
        case Not(operand):
            return has_quantifiers(operand)
        case And(operands) | Or(operands):
            return any(has_quantifiers(o) for o in operands)
        case Implies(left, right) | Iff(left, right):
            return has_quantifiers(left) or has_quantifiers(right)
    raise TypeError(f"not a formula: {formula!r}")


#: The most atoms a formula may have once its quantifiers are expanded (EXIST y,z,w over
#: 1,000 constants would be 10^9 atoms): refused before the expansion is built.
EXPANDED_MAX_ATOMS = 1_000_000


def expand_quantifiers(
    formula: Formula,
    domain_of: Callable[[str], Sequence[str]] | Mapping[str, Sequence[str]],
    max_atoms: int = EXPANDED_MAX_ATOMS,
) -> Formula:
    """Replace ``EXIST``/``FORALL`` by the disjunction/conjunction over the variables' domains.

    ``domain_of`` maps a bound variable's name to its constants. An empty domain gives the
    empty disjunction (false) or conjunction (true), as first-order semantics requires.

    Raises
    ------
    FormulaSizeError
        If the expansion would have more than ``max_atoms`` atoms.
    """
    lookup: Callable[[str], Sequence[str]]
    lookup = domain_of.__getitem__ if isinstance(domain_of, Mapping) else domain_of

    def instances(names: tuple[str, ...], body: Formula) -> tuple[Formula, ...]:
        body = visit(body)
        pools = [lookup(name) for name in names]
        atoms = _atom_count(body) * math.prod(len(pool) for pool in pools)
        if atoms > max_atoms:
            raise FormulaSizeError(
                f"expanding its quantifiers ({', '.join(names)} over "
                f"{' x '.join(str(len(p)) for p in pools)} constants) would give {atoms:,} "
                f"atoms, more than the limit of {max_atoms:,}",
                hint="quantify over fewer variables or smaller domains, or use free "
                "variables (each grounding is then a formula of its own)",
            )
        return tuple(
            substitute(body, {n: Constant(c) for n, c in zip(names, combo, strict=True)})
            for combo in product(*pools)
        )

    def visit(node: Formula) -> Formula:
        match node:
            case Exists(names, body):
                return Or(instances(names, body))
            case Forall(names, body):
                return And(instances(names, body))
        return map_children(node, visit)

    return visit(formula)


def _atom_count(formula: Formula) -> int:
    """Atoms and equalities of ``formula`` (counted without building anything)."""
    count, stack = 0, [formula]
    while stack:
        node = stack.pop()
        if isinstance(node, Atom | Equals):
            count += 1
        else:
            stack.extend(children(node))
    return count


def negation_normal_form(formula: Formula) -> Formula:
    """Only ``^``, ``v``, quantifiers and negated atoms/equalities remain."""

    def visit(node: Formula, positive: bool) -> Formula:
        match node:
            case Atom() | Equals():
                return node if positive else Not(node)
            case Not(operand):
                return visit(operand, not positive)
            case And(operands):
                parts = tuple(visit(o, positive) for o in operands)
                return And(parts) if positive else Or(parts)
            case Or(operands):
                parts = tuple(visit(o, positive) for o in operands)
                return Or(parts) if positive else And(parts)
            case Implies(left, right):
                return visit(Or((Not(left), right)), positive)
            case Iff(left, right):
                both = And((left, right))
                neither = And((Not(left), Not(right)))
                return visit(Or((both, neither)), positive)
            case Exists(names, body):
                inner = visit(body, positive)
                return Exists(names, inner) if positive else Forall(names, inner)
            case Forall(names, body):
                inner = visit(body, positive)
                return Forall(names, inner) if positive else Exists(names, inner)
        raise TypeError(f"not a formula: {node!r}")

    return visit(formula, True)


def _equality_value(eq: Equals) -> bool | None:
    """Truth of an equality decidable without a world (same term, or two constants)."""
    if eq.left == eq.right or (
        isinstance(eq.left, Variable)
        and isinstance(eq.right, Variable)
        and eq.left.name == eq.right.name
    ):
        return True
    if isinstance(eq.left, Constant) and isinstance(eq.right, Constant):
        return eq.left.name == eq.right.name
    return None


def _literal_key(literal: Literal) -> tuple[object, bool]:
    # Variables compare with their '+' marker; for clause simplification only names matter.
    atom = literal.atom
    if isinstance(atom, Atom):
        args = tuple(("v", a.name) if isinstance(a, Variable) else ("c", a.name) for a in atom.args)
        return (("atom", atom.predicate, args), literal.positive)
    sides = tuple(
        ("v", t.name) if isinstance(t, Variable) else ("c", t.name) for t in (atom.left, atom.right)
    )
    return (("eq", *sorted(sides)), literal.positive)


def _simplify_clause(literals: Sequence[Literal]) -> Clause | None:
    """Merge duplicates, drop false ground equalities; ``None`` if the clause is a tautology."""
    seen: dict[tuple[object, bool], Literal] = {}
    for literal in literals:
        if isinstance(literal.atom, Equals):
            value = _equality_value(literal.atom)
            if value is not None:
                if value == literal.positive:
                    return None
                continue
        key = _literal_key(literal)
        if (key[0], not key[1]) in seen:
            return None
        seen.setdefault(key, literal)
    return tuple(seen.values())


#: The most clauses one formula's conjunctive normal form may have. Distributing a
#: disjunction over conjunctions multiplies clause counts: ``S(x) => EXIST y (P(y) ^ Q(y))``
#: over 24 constants is 2^24 clauses (gigabytes, minutes) -- refused before it is built.
CNF_MAX_CLAUSES = 100_000


def to_cnf(formula: Formula, max_clauses: int = CNF_MAX_CLAUSES) -> Cnf:
    """Conjunctive normal form of a quantifier-free formula.

    Raises
    ------
    ValueError
        If the formula still has quantifiers (expand them first).
    FormulaSizeError
        If the form would have more than ``max_clauses`` clauses (counted before any is
        built, so that the refusal is immediate).

    >>> from mlncla.logic.formula import Atom, Implies, Variable
    >>> p, q = Atom("P", (Variable("x"),)), Atom("Q", (Variable("x"),))
    >>> [[(lit.positive, lit.atom.predicate) for lit in c] for c in to_cnf(Implies(p, q))]
    [[(False, 'P'), (True, 'Q')]]
    """
    if has_quantifiers(formula):
        raise ValueError("to_cnf needs a quantifier-free formula; call expand_quantifiers first")

    def clauses(node: Formula) -> list[list[Literal]]:
        match node:
            case Atom() | Equals():
                return [[Literal(node, True)]]
            case Not(Atom() | Equals() as inner):
                return [[Literal(inner, False)]]
            case And(operands):
                out: list[list[Literal]] = []
                for operand in operands:
                    out.extend(clauses(operand))
                    _check_size(len(out), max_clauses)
                return out
            case Or(operands):
                acc: list[list[Literal]] = [[]]
                for operand in operands:
                    part = clauses(operand)
                    _check_size(len(acc) * len(part), max_clauses)
                    acc = [left + right for left in acc for right in part]
                    acc = [c for c in acc if _simplify_clause(c) is not None]
                return acc
        raise TypeError(f"not in negation normal form: {node!r}")

    result: dict[tuple[object, ...], Clause] = {}
    for raw in clauses(negation_normal_form(formula)):
        clause = _simplify_clause(raw)
        if clause is None:
            continue
        key = tuple(sorted((_literal_key(lit) for lit in clause), key=repr))
        result.setdefault(key, clause)
    return tuple(result.values())


def _check_size(count: int, max_clauses: int) -> None:
    if count > max_clauses:
        raise FormulaSizeError(
            f"its conjunctive normal form would have more than {max_clauses:,} clauses "
            f"(at least {count:,}): an EXIST (or a negated FORALL) under a disjunction, or a "
            "disjunction of conjunctions, expands into one clause per combination",
            hint="split the formula into smaller ones, or name the conjunction under the "
            "EXIST with a predicate of its own defined by a hard formula "
            "(H(y) <=> P(y) ^ Q(y).), so that the EXIST is over one atom",
        )
