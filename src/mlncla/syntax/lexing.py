"""Line continuation for the line-oriented Alchemy syntax.

A newline ends a statement, except inside parentheses, brackets or braces and right after a binary
connective or a comma; there it is dropped before the parser sees it, so a formula can be
continued over several lines::

    Friends(x, y) ^ Smokes(x) =>
        Smokes(y)
"""

from __future__ import annotations

from collections.abc import Iterator

from lark import Token

__all__ = ["LineContinuation"]

_OPENERS = {"_LPAR", "_LBRACKET", "TYPE_OPEN"}
_CLOSERS = {"_RPAR", "_RBRACKET", "_RBRACE"}
_CONTINUES = {"_AND", "_OR", "_IMPLIES", "_IFF", "_COMMA", "QUANTIFIER"}


class LineContinuation:
    """A lark post-lexer that removes newlines which do not end a statement."""

    always_accept = ("_NL",)

    def process(self, stream: Iterator[Token]) -> Iterator[Token]:
        """The token stream without the newlines inside brackets or after an operator or
        comma, where a statement continues on the next line."""
        depth = 0
        previous: str | None = None
        for token in stream:
            if token.type == "_NL":
                if depth > 0 or previous in _CONTINUES:
                    continue
            elif token.type in _OPENERS:
                depth += 1
            elif token.type in _CLOSERS:
                depth = max(depth - 1, 0)
            previous = token.type
            yield token
