"""Request text -> model objects, through the same parsers (and error positions) as the CLI.

Evidence comes as Alchemy ``.db`` text or as a list of atoms, one per line of a virtual
file (item ``i`` is line ``i + 1``); formulas as ``.mln`` text, parsed against the
knowledge base's declarations. Each text is named (``evidence_name``, ``formulas_name``)
so that an error points at ``name:line:col`` exactly as ``mlncla kb learn`` would for a
file of that name. ``#include`` is refused: a client may not make the server read files.
"""

from __future__ import annotations

import functools
import re

from mlncla.errors import MlnclaError, SourceSpan
from mlncla.model.evidence import Database
from mlncla.model.mln import MLN
from mlncla.model.signature import Signature
from mlncla.syntax import parse_database, parse_mln

__all__ = [
    "ServiceInputError",
    "ServiceNotFoundError",
    "check_text",
    "evidence_text",
    "parse_evidence",
    "parse_formulas",
]


class ServiceInputError(MlnclaError, ValueError):
    """A request is well-formed JSON but cannot be used (e.g. an ``#include``)."""


class ServiceNotFoundError(MlnclaError, LookupError):
    """A request names something the knowledge base does not have (a category)."""


_SURROGATE = re.compile("[\ud800-\udfff]")


def check_text(text: str, name: str) -> str:
    r"""``text``, if it is Unicode text: JSON may escape half of a UTF-16 pair
    (``"\ud800"``), which no file can hold and no answer can be encoded with.

    >>> check_text("IsA(Cup, Container)", "evidence.db")
    'IsA(Cup, Container)'
    >>> check_text("IsA(Cup, Container)\nIsA(\ud800, Cup)", "evidence.db")
    Traceback (most recent call last):
    ...
    mlncla.service.inputs.ServiceInputError: evidence.db:2:5: a lone surrogate '\ud800' is not text
        IsA(\ud800, Cup)
            ^~~~~~
    hint: send the character itself (JSON escapes of characters above U+FFFF come in pairs)
    """
    found = _SURROGATE.search(text)
    if found is None:
        return text
    start = text.rfind("\n", 0, found.start()) + 1
    end = text.find("\n", found.start())
    line = text[start : len(text) if end < 0 else end]
    column = found.start() - start + 1
    raise ServiceInputError(
        f"a lone surrogate {found.group()!r} is not text",
        span=SourceSpan(
            name,
            text.count("\n", 0, start) + 1,
            column,
            column + len("\\ud800"),  # the width of the escape the excerpt shows
            line_text=line.encode("utf-8", "backslashreplace").decode("utf-8"),
        ),
        hint="send the character itself (JSON escapes of characters above U+FFFF come in pairs)",
    )


def evidence_text(evidence: str | list[str], name: str) -> str:
    """The ``.db`` text of a request's evidence (a list holds one atom per item).

    >>> evidence_text(["IsA(Cup, Container)", "!HasAffordance(Cup, Sit)"], "evidence")
    'IsA(Cup, Container)\\n!HasAffordance(Cup, Sit)\\n'
    """
    if isinstance(evidence, str):
        return check_text(evidence, name)
    for position, atom in enumerate(evidence):
        if "\n" in atom or "\r" in atom:
            raise ServiceInputError(
                f"evidence item {position} holds a line break: {atom!r}",
                span=SourceSpan(name, position + 1, 1),
                hint="send one atom per list item, or the whole database as one string",
            )
    return check_text("".join(atom + "\n" for atom in evidence), name)


def parse_evidence(evidence: str | list[str], name: str) -> Database:
    """Parse a request's evidence (the same small text twice is parsed once: a robot
    asks about the same scene again and again).

    Raises
    ------
    MlnSyntaxError, ServiceInputError
        With ``name:line:col``.
    """
    text = evidence_text(evidence, name)
    if len(text) <= _CACHED_TEXT:
        return _parse_cached(text, name)
    return parse_database(text, path=name)


_CACHED_TEXT = 64 * 1024  # bytes; larger evidence is parsed every time


@functools.lru_cache(maxsize=128)
def _parse_cached(text: str, name: str) -> Database:
    return parse_database(text, path=name)  # a Database is immutable; errors are not cached


def parse_formulas(text: str, name: str, signature: Signature) -> MLN:
    """Parse a request's ``.mln`` text against the knowledge base's declarations.

    Raises
    ------
    MlnSyntaxError, SemanticError, ServiceInputError
        With ``name:line:col``.
    """
    check_text(text, name)
    for number, line in enumerate(text.splitlines(), start=1):
        found = line.find("#include")  # anywhere, even where the grammar would not take it
        if found >= 0:
            column = found + 1
            raise ServiceInputError(
                "#include is not allowed in formulas sent to the service",
                span=SourceSpan(name, number, column, column + len("#include"), line),
                hint="paste the included file's text in place of the #include line",
            )
    return parse_mln(text, path=name, signature=signature)
