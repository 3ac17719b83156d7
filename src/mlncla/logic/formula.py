"""First-order formulas as frozen, slotted trees.

A formula never points at a model: predicates are referred to by name and terms are plain
variables or constants. Source positions ride along (``span``) for error messages but take
no part in equality or hashing, so ``parse(print(f)) == f`` compares structure only.

Conjunctions and disjunctions are n-ary (nested ones are flattened when parsed); ``=>`` and
``<=>`` are binary and, as in Alchemy, left-associative.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TypeAlias

from mlncla.errors import SourceSpan

__all__ = [
    "And",
    "Atom",
    "Constant",
    "Equals",
    "Exists",
    "Forall",
    "Formula",
    "Iff",
    "Implies",
    "Not",
    "Or",
    "Term",
    "Variable",
]


@dataclass(frozen=True, slots=True)
class Variable:
    """A logical variable; ``plus`` marks a per-constant weight template (``+x``)."""

    name: str
    plus: bool = False
    span: SourceSpan | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Constant:
    """A constant symbol (``Anna``, ``"New York"``, ``3``)."""

    name: str
    span: SourceSpan | None = field(default=None, compare=False, repr=False)


Term: TypeAlias = Variable | Constant


@dataclass(frozen=True, slots=True)
class Atom:
    """``Predicate(term, ...)``."""

    predicate: str
    args: tuple[Term, ...]
    span: SourceSpan | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Equals:
    """``left = right`` between two terms (``!=`` is ``Not(Equals(...))``)."""

    left: Term
    right: Term
    span: SourceSpan | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Not:
    """``!operand``: the negation of a formula."""

    operand: Formula


@dataclass(frozen=True, slots=True)
class And:
    """``a ^ b ^ ...``: the conjunction of two or more formulas."""

    operands: tuple[Formula, ...]


@dataclass(frozen=True, slots=True)
class Or:
    """``a v b v ...``: the disjunction of two or more formulas."""

    operands: tuple[Formula, ...]


@dataclass(frozen=True, slots=True)
class Implies:
    """``antecedent => consequent``."""

    antecedent: Formula
    consequent: Formula


@dataclass(frozen=True, slots=True)
class Iff:
    """``left <=> right``: true when both sides have the same truth value."""

    left: Formula
    right: Formula


@dataclass(frozen=True, slots=True)
class Exists:
    """``EXIST x, y body``: true when ``body`` holds for some binding of ``variables``."""

    variables: tuple[str, ...]
    body: Formula


@dataclass(frozen=True, slots=True)
class Forall:
    """``FORALL x, y body``: true when ``body`` holds for every binding of ``variables``."""

    variables: tuple[str, ...]
    body: Formula


Formula: TypeAlias = Atom | Equals | Not | And | Or | Implies | Iff | Exists | Forall
