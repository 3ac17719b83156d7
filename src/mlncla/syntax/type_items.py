"""The constants of a type declaration: ``t = {A, "B c", 3}`` or ``n = {1,...,5}``."""

from __future__ import annotations

from typing import TYPE_CHECKING

from mlncla.errors import MlnSyntaxError, SourceSpan
from mlncla.syntax.mln_statements import TypeStatement, canonical_integer

if TYPE_CHECKING:  # the grammar's tokens; this module does not load lark
    from lark import Token

__all__ = ["MAX_RANGE", "type_constants"]

MAX_RANGE = 1_000_000  # constants in one integer range {first,...,last}


def type_constants(statement: TypeStatement) -> tuple[str, ...]:
    """The constants in order, duplicates dropped; a range expanded.

    Raises
    ------
    MlnSyntaxError
        A malformed or empty range, or one of more than :data:`MAX_RANGE` constants.
    """
    items = statement.items
    dots = [i for i, t in enumerate(items) if t.type == "DOTS"]
    if dots:
        if len(items) != 3 or dots != [1] or items[0].type != "INT" or items[2].type != "INT":
            raise MlnSyntaxError(
                f"an integer range is written '{statement.name} = {{first,...,last}}'",
                span=_token_span(statement, items[dots[0]]),
            )
        for bound in (items[0], items[2]):
            if len(bound.lstrip("+-").lstrip("0")) > 18:
                raise MlnSyntaxError(
                    f"integer range bound '{bound[:20]}...' ({len(bound)} characters) is too large",
                    span=_token_span(statement, bound),
                    hint=f"an integer range holds at most {MAX_RANGE:,} constants",
                )
        first, last = int(items[0]), int(items[2])
        if first > last:
            raise MlnSyntaxError(
                f"integer range {first},...,{last} is empty (first > last)",
                span=_token_span(statement, items[0]),
            )
        if last - first + 1 > MAX_RANGE:
            raise MlnSyntaxError(
                f"integer range {first},...,{last} has {last - first + 1:,} constants "
                f"(at most {MAX_RANGE:,})",
                span=_token_span(statement, items[0]),
                hint="use a smaller range; every constant becomes ground atoms",
            )
        return tuple(str(i) for i in range(first, last + 1))
    names = []
    for token in items:
        text = str(token)
        names.append(
            text[1:-1]
            if token.type == "STRING"
            else canonical_integer(text)
            if token.type == "INT"
            else text
        )
    return tuple(dict.fromkeys(names))


def _token_span(statement: TypeStatement, token: Token) -> SourceSpan:
    span = statement.span
    return SourceSpan(
        span.path, token.line or span.line, token.column or 1, token.end_column, span.line_text
    )
