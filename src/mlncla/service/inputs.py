"""Request text -> model objects, through the same parsers (and error positions) as the CLI.

Evidence comes as Alchemy ``.db`` text or as a list of atoms, one per line of a virtual
file (item ``i`` is line ``i + 1``); formulas as ``.mln`` text, parsed against the
knowledge base's declarations. Each text is named (``evidence_name``, ``formulas_name``)
so that an error points at ``name:line:col`` exactly as ``mlncla kb learn`` would for a
file of that name. ``#include`` is refused: a client may not make the server read files.
"""

from __future__ import annotations

import functools

from mlncla.errors import MlnclaError, SourceSpan
from mlncla.model.evidence import Database
from mlncla.model.mln import MLN
from mlncla.model.signature import Signature
from mlncla.syntax import parse_database, parse_mln

__all__ = [
    "ServiceInputError",
    "ServiceNotFoundError",
    "evidence_text",
    "parse_evidence",
    "parse_formulas",
]


class ServiceInputError(MlnclaError, ValueError):
    """A request is well-formed JSON but cannot be used (e.g. an ``#include``)."""


class ServiceNotFoundError(MlnclaError, LookupError):
    """A request names something the knowledge base does not have (a category)."""


def evidence_text(evidence: str | list[str], name: str) -> str:
    """The ``.db`` text of a request's evidence (a list holds one atom per item).

    >>> evidence_text(["IsA(Cup, Container)", "!HasAffordance(Cup, Sit)"], "evidence")
    'IsA(Cup, Container)\\n!HasAffordance(Cup, Sit)\\n'
    """
    if isinstance(evidence, str):
        return evidence
    for position, atom in enumerate(evidence):
        if "\n" in atom or "\r" in atom:
            raise ServiceInputError(
                f"evidence item {position} holds a line break: {atom!r}",
                span=SourceSpan(name, position + 1, 1),
                hint="send one atom per list item, or the whole database as one string",
            )
    return "".join(atom + "\n" for atom in evidence)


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
