"""Read-only questions about formulas: atoms, variables, constants, template markers."""

from __future__ import annotations

from collections.abc import Iterator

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
    "atoms",
    "children",
    "constants",
    "free_variables",
    "plus_variables",
    "predicates",
    "terms",
]


def children(formula: Formula) -> tuple[Formula, ...]:
    """The direct sub-formulas of ``formula``."""
    kind = type(formula)  # the usual nodes first, without the class patterns' cost
    if kind is Atom:
        return ()
    if kind is Implies:
        return (formula.antecedent, formula.consequent)  # type: ignore[union-attr]
    if kind is Or or kind is And:
        return formula.operands  # type: ignore[union-attr]
    if kind is Not:
        return (formula.operand,)  # type: ignore[union-attr]
    match formula:
        case Atom() | Equals():
            return ()
        case Not(operand):
            return (operand,)
        case And(operands) | Or(operands):
            return operands
        case Implies(left, right) | Iff(left, right):
            return (left, right)
        case Exists(_, body) | Forall(_, body):
            return (body,)
    raise TypeError(f"not a formula: {formula!r}")


def _walk(formula: Formula) -> Iterator[Formula]:
    stack = [formula]
    while stack:
        node = stack.pop()
        yield node
        stack.extend(reversed(children(node)))


def atoms(formula: Formula) -> Iterator[Atom]:
    """Predicate atoms of ``formula``, left to right (equalities are not atoms here)."""
    for node in _walk(formula):
        if isinstance(node, Atom):
            yield node


def terms(formula: Formula) -> Iterator[Term]:
    """Every term occurrence, left to right, in atoms and equalities."""
    for node in _walk(formula):
        if isinstance(node, Atom):
            yield from node.args
        elif isinstance(node, Equals):
            yield node.left
            yield node.right


def predicates(formula: Formula) -> tuple[str, ...]:
    """Predicate names in order of first occurrence."""
    return tuple(dict.fromkeys(atom.predicate for atom in atoms(formula)))


def constants(formula: Formula) -> tuple[str, ...]:
    """Constant names in order of first occurrence."""
    return tuple(dict.fromkeys(t.name for t in terms(formula) if isinstance(t, Constant)))


def free_variables(formula: Formula) -> tuple[str, ...]:
    """Variables not bound by a quantifier, in order of first occurrence.

    >>> from mlncla.logic.formula import Atom, Exists, Variable
    >>> f = Exists(("y",), Atom("Friends", (Variable("x"), Variable("y"))))
    >>> free_variables(f)
    ('x',)
    """
    found: dict[str, None] = {}

    def visit(node: Formula, bound: frozenset[str]) -> None:
        match node:
            case Atom(_, args):
                for term in args:
                    if isinstance(term, Variable) and term.name not in bound:
                        found.setdefault(term.name)
            case Equals(left, right):
                for term in (left, right):
                    if isinstance(term, Variable) and term.name not in bound:
                        found.setdefault(term.name)
            case Exists(names, body) | Forall(names, body):
                visit(body, bound | frozenset(names))
            case _:
                for child in children(node):
                    visit(child, bound)

    visit(formula, frozenset())
    return tuple(found)


def plus_variables(formula: Formula) -> tuple[str, ...]:
    """Names of variables marked with ``+`` anywhere in the formula, first occurrence first.

    Asked of every template each time a model is expanded or grounded, so it walks the
    tree itself rather than through :func:`terms` (a third of the time).

    >>> from mlncla.logic.formula import Implies
    >>> f = Implies(Atom("P", (Variable("x"), Variable("c", plus=True))), Atom("Q", ()))
    >>> plus_variables(f)
    ('c',)
    """
    found: dict[str, None] = {}
    stack = [formula]
    while stack:
        node = stack.pop()
        kind = type(node)
        if kind is Atom:
            for term in node.args:  # type: ignore[union-attr]
                if type(term) is Variable and term.plus:
                    found.setdefault(term.name)
        elif kind is Implies or kind is Iff or kind is And or kind is Or or kind is Not:
            stack.extend(reversed(children(node)))
        else:
            for term in terms(node):
                if isinstance(term, Variable) and term.plus:
                    found.setdefault(term.name)
    return tuple(found)
