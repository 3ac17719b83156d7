"""Function terms become variables bound by the function's predicate (Alchemy's conversion).

A function ``location locOf(robot)`` is the predicate ``locOf(location, robot)`` whose first
(result) argument is an exactly-one block: for every robot exactly one location is true.
A formula that applies the function, ``F[locOf(r)]``, is read as

    locOf(v, r) => F[v]                 (v a fresh variable, free like r)

which, because exactly one ``v`` makes ``locOf(v, r)`` true, has the same true groundings as
``F[locOf(r)]`` plus a constant number of groundings that are always true: the same
distribution. A function term whose arguments are bound by a quantifier is bound inside
that quantifier's scope, ``Q y (FORALL v (f(v, y) => B[v]))``. Nested terms ``f(g(x))``
bind ``g``'s value first. The same term written twice in one scope is one value (one fresh
variable, so the groundings do not multiply). The fresh variables are named ``funcVar1``,
``funcVar2``, ... (skipping names the formula already uses), as Alchemy names them.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from mlncla.errors import SourceSpan
from mlncla.logic.analysis import terms
from mlncla.logic.formula import (
    And,
    Atom,
    Equals,
    Exists,
    Forall,
    Formula,
    Implies,
    Term,
    Variable,
)
from mlncla.logic.transform import map_children

__all__ = ["FunctionTerms", "FunctionUse", "is_placeholder"]

_PLACEHOLDER = "@"  # no identifier starts with it, so placeholders never meet user names
FRESH_PREFIX = "funcVar"


def is_placeholder(term: Term) -> bool:
    """Whether ``term`` is a variable the parser put in place of a function term."""
    return isinstance(term, Variable) and term.name.startswith(_PLACEHOLDER)


@dataclass(frozen=True, slots=True)
class FunctionUse:
    """One function term as written: its name, number of arguments and position, and the
    variable that stands for its value."""

    name: str
    arity: int
    span: SourceSpan | None
    variable: str = ""


class FunctionTerms:
    """The function terms of one formula, from first seen to bound and named.

    The transformer calls :meth:`term` for every ``f(...)`` (innermost first), :meth:`bind`
    at every quantifier (innermost first) and :meth:`finish` once the formula is complete.
    """

    def __init__(self) -> None:
        self._definitions: dict[str, Atom] = {}
        self._bound: set[str] = set()
        self._uses: list[FunctionUse] = []
        self._same_as: dict[str, str] = {}  # placeholder -> the one it was merged into

    def _reset(self) -> None:
        self._definitions = {}
        self._bound = set()
        self._uses = []
        self._same_as = {}

    def term(self, name: str, args: tuple[Term, ...], span: SourceSpan | None) -> Variable:
        """A placeholder variable standing for the value of ``name(args)``."""
        placeholder = Variable(f"{_PLACEHOLDER}{len(self._definitions) + 1}", False, span)
        self._definitions[placeholder.name] = Atom(name, (placeholder, *args), span)
        self._uses.append(FunctionUse(name, len(args), span))
        return placeholder

    def bind(self, names: tuple[str, ...], body: Formula) -> Formula:
        """Bind, inside the scope of ``names``, the values that depend on them."""
        pending = self._pending(body)
        selected: list[str] = []
        scope = set(names)
        changed = True
        while changed:
            changed = False
            for placeholder in pending:
                if placeholder in selected:
                    continue
                args = self._definitions[placeholder].args[1:]
                used = {t.name for t in args if isinstance(t, Variable)}
                if used & scope:
                    selected.append(placeholder)
                    scope.add(placeholder)
                    changed = True
        if not selected:
            return body
        self._bound.update(selected)
        kept, body = self._merge(tuple(selected), body)
        return Forall(kept, Implies(self._conjunction(kept), body))

    def finish(self, formula: Formula) -> tuple[Formula, tuple[FunctionUse, ...]]:
        """Bind the remaining values at the top, name the placeholders; start afresh."""
        pending = self._pending(formula)
        if pending:
            kept, formula = self._merge(pending, formula)
            formula = Implies(self._conjunction(kept), formula)
        names = self._fresh_names(formula)
        uses = tuple(
            FunctionUse(use.name, use.arity, use.span, names.get(self._resolve(placeholder), ""))
            for placeholder, use in zip(self._definitions, self._uses, strict=True)
        )
        if names:
            formula = _rename(formula, names)
        self._reset()
        return formula, uses

    def _merge(
        self, placeholders: tuple[str, ...], body: Formula
    ) -> tuple[tuple[str, ...], Formula]:
        """One placeholder for each distinct term among values bound at the same point.

        Terms bound at one point see the same binders for their variables (a term under
        a quantifier of one of its variables is bound there), so equal text is one value.
        """
        creation = {p: i for i, p in enumerate(self._definitions)}
        first: dict[tuple[object, ...], str] = {}
        merged: dict[str, str] = {}
        for placeholder in sorted(placeholders, key=creation.__getitem__):  # inner first
            atom = self._definitions[placeholder]
            key = (atom.predicate, *(_term_key(a, merged) for a in atom.args[1:]))
            if key in first:
                merged[placeholder] = first[key]
            else:
                first[key] = placeholder
        if not merged:
            return self._in_text_order(placeholders), body
        self._same_as.update(merged)
        kept = self._in_text_order(p for p in placeholders if p not in merged)
        for placeholder in kept:
            atom = self._definitions[placeholder]
            self._definitions[placeholder] = Atom(
                atom.predicate, tuple(_alias(a, merged) for a in atom.args), atom.span
            )
        return kept, _rename(body, merged)

    def _resolve(self, placeholder: str) -> str:
        while placeholder in self._same_as:
            placeholder = self._same_as[placeholder]
        return placeholder

    def _pending(self, formula: Formula) -> tuple[str, ...]:
        """Unbound placeholders used by ``formula``, directly or through another's term."""
        found: set[str] = set()
        stack = [t.name for t in terms(formula) if is_placeholder(t)]
        while stack:
            name = stack.pop()
            if name in found or name in self._bound:
                continue
            found.add(name)
            stack.extend(t.name for t in self._definitions[name].args[1:] if is_placeholder(t))
        return self._in_text_order(found)

    def _in_text_order(self, placeholders: Iterable[str]) -> tuple[str, ...]:
        """Left to right as written (the order of the fresh names and of the atoms)."""
        chosen = set(placeholders)
        creation = {p: i for i, p in enumerate(self._definitions)}

        def key(placeholder: str) -> tuple[int, int, int]:
            span = self._definitions[placeholder].span
            where = (span.line, span.column) if span is not None else (0, 0)
            return (*where, creation[placeholder])

        return tuple(sorted(chosen, key=key))

    def _conjunction(self, placeholders: tuple[str, ...]) -> Formula:
        atoms = tuple(self._definitions[p] for p in placeholders)
        return atoms[0] if len(atoms) == 1 else And(atoms)

    def _fresh_names(self, formula: Formula) -> dict[str, str]:
        used = {t.name for t in terms(formula) if isinstance(t, Variable)}
        names: dict[str, str] = {}
        counter = 0
        present = (p for p in self._definitions if p not in self._same_as)
        for placeholder in self._in_text_order(present):
            counter += 1
            while f"{FRESH_PREFIX}{counter}" in used:
                counter += 1
            names[placeholder] = f"{FRESH_PREFIX}{counter}"
        return names


def _term_key(term: Term, merged: dict[str, str]) -> tuple[str, str]:
    if isinstance(term, Variable):
        return ("variable", merged.get(term.name, term.name))
    return ("constant", term.name)


def _alias(term: Term, merged: dict[str, str]) -> Term:
    if isinstance(term, Variable) and term.name in merged:
        return Variable(merged[term.name], term.plus, term.span)
    return term


def _rename(formula: Formula, names: dict[str, str]) -> Formula:
    """Rename variables everywhere (free, bound and in quantifier lists)."""

    def term(t: Term) -> Term:
        if isinstance(t, Variable) and t.name in names:
            return Variable(names[t.name], t.plus, t.span)
        return t

    def visit(node: Formula) -> Formula:
        match node:
            case Atom(predicate, args, span):
                return Atom(predicate, tuple(term(a) for a in args), span)
            case Equals(left, right, span):
                return Equals(term(left), term(right), span)
            case Exists(variables, body) | Forall(variables, body):
                return type(node)(tuple(names.get(v, v) for v in variables), visit(body))
        return map_children(node, visit)

    return visit(formula)
