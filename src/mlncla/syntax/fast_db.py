"""Reading the plain lines of an evidence database without the grammar.

Nearly every line of a ``.db`` file is a ground atom, ``Friends(P1, P2)``, ``!Smokes(P3)``
or ``?Cancer(P4)``, with perhaps a ``//`` comment; reading them through the LALR grammar
costs about 87 µs a line (4.6 s for the 53,000 lines of friends & smokers at 10,000
people), 90 times the grounding of the same evidence. This reader matches each such line
with one regular expression and builds the literal, with the span the grammar would give
it (line and column of the mark if there is one, else of the predicate's name).

It reads only what it is sure of. A line it does not recognise (a function value
``Kitchen = locOf(R2)``, a lower-case constant, soft evidence, anything malformed) is left
to the grammar: its number takes the literal's place in :func:`read_plain_lines`'s answer.
A text with a block comment (which may span lines) is left to the grammar whole (None).
The caller (:mod:`mlncla.syntax.db_parser`) parses the lines left over with the grammar,
and the whole file with it if any of them fails, so every error keeps the grammar's message
and position.
"""

from __future__ import annotations

import re

from mlncla.errors import SourceSpan
from mlncla.model.evidence import GroundLiteral, Truth
from mlncla.syntax.source import SourceText

__all__ = ["read_plain_lines"]

# The terminals of grammar/db.lark, and the white space it ignores.
_SPACE = r"[ \t\f\r]*"
_NAME = r"[A-Za-z_][A-Za-z0-9_']*(?:-[A-Za-z0-9_']+)*"
_STRING = r'"[^"\n]*"'
_INT = r"-?[0-9]+"
_ARGUMENT = rf"(?:{_NAME}|{_STRING}|{_INT})"
# After an argument comes white space, ',' or ')', so none of the alternatives can stop
# short of where the grammar's longest-match lexer would (a NAME cannot end before '-x',
# an INT before '.5' or 'e3'): a line either matches as the grammar reads it or not at all.
_LINE = re.compile(
    rf"{_SPACE}(?P<mark>[!?])?{_SPACE}(?P<name>{_NAME}){_SPACE}"
    rf"(?:\({_SPACE}(?P<args>{_ARGUMENT}(?:{_SPACE},{_SPACE}{_ARGUMENT})*)?{_SPACE}\))?"
    rf"{_SPACE}(?://.*)?"
)
# The usual line, ``!Friends(P1, P2)``, tried first: the general pattern's optional spaces
# and comment cost as much again. Its names have no hyphen, so each ends where the
# character after it (',', ' ' or ')') says, as with the grammar's lexer.
_COMMON = re.compile(
    r"([!?]?)([A-Za-z_][A-Za-z0-9_']*)\(([A-Z][A-Za-z0-9_']*(?:, ?[A-Z][A-Za-z0-9_']*)*)\)"
)
_BLANK = re.compile(rf"{_SPACE}(?://.*)?")
_ARGUMENTS = re.compile(rf"{_SPACE}({_ARGUMENT}){_SPACE}(?:,|$)")
_SIMPLE_ARGUMENT = re.compile(r"[A-Z][A-Za-z0-9_']*(?:-[A-Za-z0-9_']+)*")
_TRUTH = {None: Truth.TRUE, "!": Truth.FALSE, "?": Truth.UNKNOWN}


def _constant(text: str) -> str | None:
    """The constant an argument's text denotes, or None for one the grammar rejects."""
    first = text[0]
    if first == '"':
        return text[1:-1]
    if first == "-" or first.isdigit():
        sign = "-" if first == "-" else ""
        digits = text.lstrip("-").lstrip("0") or "0"
        return "0" if digits == "0" else sign + digits  # as canonical_integer
    if first.islower():
        return None  # a variable's name: the grammar's error
    return text


def _arguments(text: str | None) -> tuple[str, ...] | None:
    if text is None:
        return ()
    if '"' not in text:
        parts = [part.strip(" \t\f\r") for part in text.split(",")]
        if all(_SIMPLE_ARGUMENT.fullmatch(part) for part in parts):
            return tuple(parts)
    else:
        parts = _ARGUMENTS.findall(text)
    constants = [_constant(part) for part in parts]
    if any(c is None for c in constants):
        return None
    return tuple(c for c in constants if c is not None)


def read_plain_lines(source: SourceText) -> list[GroundLiteral | int] | None:
    """The literals of ``source`` in file order, with the (1-based) number of each line
    left to the grammar in its place; None if the grammar must read the whole text.

    >>> items = read_plain_lines(SourceText("Smokes(Anna)\\n!Friends(Anna, 7)\\nK = f(A)"))
    >>> [(i.predicate, i.args, i.truth.name) for i in items[:2]], items[2]
    ([('Smokes', ('Anna',), 'TRUE'), ('Friends', ('Anna', '7'), 'FALSE')], 3)
    """
    text = source.text
    if "/*" in text:
        return None
    path = source.path
    lines = source.lines
    count = len(lines)
    match_line = _LINE.fullmatch
    items: list[GroundLiteral | int] = []
    append = items.append
    match_common = _COMMON.fullmatch
    for number, line in enumerate(text.split("\n"), 1):
        common = match_common(line)
        if common is not None:
            mark, name, listed = common.groups()
            args = tuple(listed.replace(" ", "").split(","))
            column = 1
            end = 2 if mark else 1 + len(name)
        else:
            found = match_line(line)
            if found is None:
                if _BLANK.fullmatch(line) is None:
                    append(number)
                continue
            parsed = _arguments(found["args"])
            if parsed is None:
                append(number)
                continue
            args = parsed
            mark, name = found["mark"], found["name"]
            # the span of the grammar's token: the mark, else the name
            column = found.start("mark" if mark else "name") + 1
            end = column + (1 if mark else len(name))
        # the line's text as SourceText.span takes it (its lines may break at more than '\n')
        shown = lines[number - 1] if number <= count else ""
        append(
            GroundLiteral(
                name, args, _TRUTH[mark or None], SourceSpan(path, number, column, end, shown)
            )
        )
    return items
