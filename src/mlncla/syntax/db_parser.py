"""Parsing evidence databases (``.db``): one ground literal per line.

``P(A, B)`` is true, ``!P(A, B)`` false, ``?P(A, B)`` unknown; ``//`` and ``/* */`` comments
and blank lines are ignored. Arguments are constants: capitalised names, quoted strings or
integers. A function's value is written as Alchemy writes it, value first:
``Kitchen = locOf(R2)`` (the true atom ``locOf(Kitchen, R2)`` of the function's predicate).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

from mlncla.model.evidence import MAX_GROUND_ATOMS, Database, Evidence, GroundLiteral
from mlncla.model.mln import MLN
from mlncla.model.signature import Signature
from mlncla.syntax.fast_db import read_plain_lines
from mlncla.syntax.source import SourceText, read_source

__all__ = ["load_database", "load_evidence", "parse_database"]


def _parse(source: SourceText) -> Database:
    """The plain lines read by :mod:`mlncla.syntax.fast_db`, the rest by the grammar; the
    whole file by the grammar if any line fails, so that errors are the grammar's."""
    items = read_plain_lines(source)
    if items is not None:
        literals = _with_grammar_lines(source, items)
        if literals is not None:
            return Database(literals, source.path)
    # Imported here: the grammar (lark) is not loaded for files of plain atoms.
    from mlncla.syntax.db_grammar import parse_with_grammar

    return parse_with_grammar(source)


def _with_grammar_lines(
    source: SourceText, items: list[GroundLiteral | int]
) -> tuple[GroundLiteral, ...] | None:
    """The literals, with the lines the plain reader left (their numbers in ``items``)
    read by the grammar in one pass over the text with every other line made blank, so
    that their tokens keep their lines and columns; None if the grammar fails there."""
    left = [item for item in items if isinstance(item, int)]
    if not left:
        return tuple(item for item in items if not isinstance(item, int))
    from mlncla.syntax.db_grammar import parse_lines_with_grammar

    lines = source.text.split("\n")
    kept = set(left)
    masked = "\n".join(line if n in kept else "" for n, line in enumerate(lines, 1))
    read = parse_lines_with_grammar(source, masked)
    if read is None or len(read) != len(left):
        return None
    by_line = iter(read)
    return tuple(next(by_line) if isinstance(item, int) else item for item in items)


def parse_database(text: str, *, path: str = "<string>") -> Database:
    """Parse evidence text into a :class:`~mlncla.model.Database` (not yet validated).

    Validation against a model happens in :meth:`mlncla.model.Evidence.from_databases`.

    Raises
    ------
    MlnSyntaxError, UnsupportedSyntaxError

    Examples
    --------
    >>> db = parse_database("Smokes(Anna)\\n!Smokes(Bob)\\n?Cancer(Anna)")
    >>> [(lit.predicate, lit.args, lit.truth.name) for lit in db.literals][1]
    ('Smokes', ('Bob',), 'FALSE')
    """
    return _parse(SourceText(text, path))


def load_database(path: str | Path) -> Database:
    """Read and parse a ``.db`` file.

    Raises
    ------
    InputFileError, MlnSyntaxError, UnsupportedSyntaxError
    """
    return _parse(read_source(path))


def load_evidence(
    model: MLN | Signature,
    paths: Sequence[str | Path],
    *,
    query: Iterable[str] = (),
    open_world: Iterable[str] = (),
    closed_world: Iterable[str] = (),
    max_atoms: int = MAX_GROUND_ATOMS,
) -> Evidence:
    """Read evidence databases and validate them against a model, as Alchemy's ``-e``
    (``max_atoms`` as in :meth:`~mlncla.model.Evidence.from_databases`).

    Raises
    ------
    InputFileError, MlnSyntaxError, SemanticError
        With the file, line and column of the offending literal.
    GroundingLimitError
        The model and evidence have more than ``max_atoms`` ground atoms.
    """
    signature = model.signature if isinstance(model, MLN) else model
    return Evidence.from_databases(
        signature,
        [load_database(p) for p in paths],
        query=query,
        open_world=open_world,
        closed_world=closed_world,
        max_atoms=max_atoms,
    )
