"""Reading source files and turning lark's exceptions into mlncla errors with positions."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # lark is imported only where a grammar parses (not for plain .db files)
    from lark import Token
    from lark.exceptions import UnexpectedInput

from mlncla.errors import InputFileError, MlnSyntaxError, SourceSpan, UnsupportedSyntaxError

__all__ = ["SourceText", "read_source", "syntax_error"]

# How a terminal is shown to a user in "expected ..." lists.
_TERMINAL_NAMES = {
    "_AND": "'^'",
    "_OR": "'v'",
    "_IMPLIES": "'=>'",
    "_IFF": "'<=>'",
    "_LPAR": "'('",
    "_RPAR": "')'",
    "_RBRACE": "'}'",
    "_LBRACKET": "'['",
    "_RBRACKET": "']'",
    "COLON": "':'",
    "NUMERIC_FACTOR": "'*'",
    "_COMMA": "','",
    "_NL": "end of line",
    "$END": "end of file",
    "BANG": "'!'",
    "PLUS": "'+'",
    "STAR": "'*'",
    "EQUALS": "'='",
    "NOT_EQUALS": "'!='",
    "FULLSTOP": "'.'",
    "DOTS": "'...'",
    "NAME": "a name",
    "STRING": "a quoted constant",
    "INT": "an integer",
    "NUMBER": "a weight",
    "QUANTIFIER": "EXIST/FORALL",
    "TYPE_OPEN": "'= {'",
    "INCLUDE": "#include",
    "MARK": "'!' or '?'",
    "LOGX": "logx(...)",
}


class SourceText:
    """The text of one source, split into lines for error excerpts."""

    __slots__ = ("lines", "path", "text")

    def __init__(self, text: str, path: str = "<string>") -> None:
        self.text = text
        self.path = path
        self.lines = text.splitlines()

    def span(self, line: int, column: int, end_column: int | None = None) -> SourceSpan:
        """The span at ``line``:``column`` (1-based), up to ``end_column`` if given, with the
        line's text for error excerpts (empty if ``line`` is outside the text)."""
        line_text = self.lines[line - 1] if 0 < line <= len(self.lines) else ""
        return SourceSpan(self.path, line, column, end_column, line_text)

    def token_span(self, token: Token) -> SourceSpan:
        """The span of a lark token (line 1, column 1 if the token has no position)."""
        line = token.line if token.line is not None else 1
        column = token.column if token.column is not None else 1
        end = token.end_column if token.end_line == token.line else None
        return self.span(line, column, end)


def read_source(path: str | Path) -> SourceText:
    """Read a UTF-8 file; missing or unreadable files raise :class:`InputFileError`.

    A leading byte-order mark (Windows editors write one) is dropped, as Alchemy reads
    such files; it is not part of the first line, so positions stay those an editor shows.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputFileError(
            f"file not found: {p}", hint="check the path (relative paths start at the cwd)"
        ) from None
    except IsADirectoryError:
        raise InputFileError(f"{p} is a directory, not a file") from None
    except UnicodeDecodeError as exc:
        raise InputFileError(
            f"{p} is not UTF-8 text (byte {exc.start})", hint="save the file as UTF-8"
        ) from None
    except OSError as exc:
        raise InputFileError(f"cannot read {p}: {exc.strerror}") from None
    except ValueError as exc:  # a NUL byte in the name
        raise InputFileError(f"cannot read {p!r}: {exc}", hint="remove the NUL") from None
    return SourceText(text.removeprefix("\ufeff"), str(path))


def _expected(names: Sequence[str]) -> str:
    shown = sorted({_TERMINAL_NAMES.get(n, n) for n in names if not n.startswith("__")})
    if not shown:
        return ""
    if len(shown) > 8:
        shown = [*shown[:8], "..."]
    return "expected " + ", ".join(shown)


def _arithmetic(source: SourceText, position: int | None) -> bool:
    """Whether an operator at ``position`` follows a term, as in ``t+1`` or ``t++``."""
    if position is None or position >= len(source.text) or source.text[position] not in "+-*/%":
        return False
    before = source.text[:position].rstrip(" \t")
    return bool(before) and (before[-1].isalnum() or before[-1] in "_')\"")


def _arithmetic_error(span: SourceSpan) -> UnsupportedSyntaxError:
    return UnsupportedSyntaxError(
        "arithmetic terms ('t+1', 't++', 'i-1'; Alchemy's internal functions) are not supported",
        span=span,
        hint="declare the relation as a predicate, e.g. Next(time, time), and give its true "
        "atoms in the evidence",
    )


def syntax_error(source: SourceText, error: UnexpectedInput) -> MlnSyntaxError:
    """Translate a lark parse failure into an :class:`MlnSyntaxError` with a caret."""
    from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedToken

    line = getattr(error, "line", None) or 1
    column = getattr(error, "column", None) or 1
    if isinstance(error, UnexpectedCharacters | UnexpectedToken):
        position = (
            error.token.start_pos
            if isinstance(error, UnexpectedToken) and error.token.type != "$END"
            else getattr(error, "pos_in_stream", None)
        )
        if _arithmetic(source, position):
            return _arithmetic_error(source.span(line, column))
    if isinstance(error, UnexpectedCharacters):
        char = source.text[error.pos_in_stream] if error.pos_in_stream is not None else "?"
        return MlnSyntaxError(
            f"unexpected character {char!r}",
            span=source.span(line, column),
            hint=_expected(sorted(error.allowed or ())) or None,
        )
    if isinstance(error, UnexpectedToken):
        token = error.token
        if token.type == "$END":
            last = max(len(source.lines), 1)
            span = source.span(last, len(source.lines[-1]) + 1 if source.lines else 1)
            what = "unexpected end of file"
        else:
            span = source.token_span(token)
            shown = "end of line" if token.type == "_NL" else repr(str(token))
            what = f"unexpected {shown}"
        return MlnSyntaxError(what, span=span, hint=_expected(sorted(error.expected)) or None)
    if isinstance(error, UnexpectedEOF):
        last = max(len(source.lines), 1)
        return MlnSyntaxError(
            "unexpected end of file",
            span=source.span(last, 1),
            hint=_expected(sorted(error.expected)) or None,
        )
    return MlnSyntaxError(str(error), span=source.span(line, column))
