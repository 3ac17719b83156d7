"""The statements of a ``.mln`` file, as the readers give them to the model builder.

Both readers produce these: the grammar's (:mod:`mlncla.syntax.mln_transformer`, lark)
and the plain-line reader (:mod:`mlncla.syntax.fast_mln`); neither decides what a
statement means (:mod:`mlncla.syntax.mln_builder` does), and this module loads no lark.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from mlncla.errors import SourceSpan
from mlncla.logic.formula import Atom, Formula, Term
from mlncla.syntax.functions import FunctionUse

if TYPE_CHECKING:
    from lark import Token

__all__ = [
    "DeclarationAtom",
    "DomainStatement",
    "FormulaStatement",
    "FunctionStatement",
    "IncludeStatement",
    "PlainFormulaStatement",
    "TypeStatement",
    "canonical_integer",
]


@dataclass(frozen=True, slots=True)
class TypeStatement:
    """``name = {A, B, 1...3}``: a type declaration, its items as lexer tokens (expanded
    by :func:`mlncla.syntax.type_items.type_constants`)."""

    name: str
    items: tuple[Token, ...]
    span: SourceSpan


@dataclass(frozen=True, slots=True)
class DomainStatement:
    """A type declaration whose constants are known already: ``t = {A, B}`` of names."""

    name: str
    constants: tuple[str, ...]
    span: SourceSpan


@dataclass(frozen=True, slots=True)
class IncludeStatement:
    """``#include "path"``, the path as written."""

    path: str
    span: SourceSpan


@dataclass(frozen=True, slots=True)
class FunctionStatement:
    """``location locOf(robot)``: return type, name, argument types."""

    result: str
    name: str
    arguments: tuple[str, ...]
    span: SourceSpan
    type_spans: tuple[SourceSpan, ...]


@dataclass(frozen=True, slots=True)
class DeclarationAtom:
    """An atom with a ``!`` after an argument: only valid as a predicate declaration."""

    predicate: str
    args: tuple[Term, ...]
    block: int
    span: SourceSpan


@dataclass(frozen=True, slots=True)
class FormulaStatement:
    """A formula line: its weight (None if none is written), body, whether it is hard
    (final ``.``), positions, and the function terms written in it."""

    weight: float | None
    body: Formula | DeclarationAtom
    hard: bool
    span: SourceSpan
    weight_span: SourceSpan | None
    functions: tuple[FunctionUse, ...] = ()


@dataclass(frozen=True, slots=True)
class PlainFormulaStatement:
    """A formula statement without quantifiers, equalities, ``*`` atoms or function
    terms, with its atoms left to right: the builder then has nothing to rename or
    expand, and types the formula from its atoms alone."""

    statement: FormulaStatement
    atoms: tuple[Atom, ...]


def canonical_integer(text: str) -> str:
    """``"-007"`` -> ``"-7"``, ``"-0"`` -> ``"0"``, for integers of any length.

    >>> canonical_integer("-007"), canonical_integer("-0"), canonical_integer("12")
    ('-7', '0', '12')
    """
    sign = "-" if text.startswith("-") else ""
    digits = text.lstrip("+-").lstrip("0") or "0"
    return "0" if digits == "0" else sign + digits
