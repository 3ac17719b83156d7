"""How a step is stored: its row, the row's checksum, and decoding it (typed errors only).

Every row of ``steps`` carries ``checksum``, the SHA-256 of all its other columns as stored
(the number, time, kind, inputs, compressed report and knowledge, base and depth), each
written with its SQLite type and length so that no two rows share an encoding. Every read
of a row checks it, so a flipped byte anywhere in a step is found before the step is used;
a row whose checksum matches but does not decode (written by a faulty build) is damage too.
Either is a :class:`~mlncla.store.errors.KnowledgeBaseDamagedError` naming the step.

>>> values = (1, "2026-01-01T00:00:00+00:00", "learn", "{}", pack({}), pack({}), 0, 1)
>>> row = StoredStep(*values, row_checksum(values))
>>> row.verified(Path("robot.kb")) is row
True
>>> print(StoredStep(*values[:3], '{"x": 1}', *values[4:], row.checksum).verified(
...     Path("robot.kb")))
Traceback (most recent call last):
...
mlncla.store.errors.KnowledgeBaseDamagedError: robot.kb is damaged: step 1: checksum mismatch ...
hint: restore robot.kb from a backup; 'mlncla kb verify robot.kb' lists every damaged step
"""

from __future__ import annotations

import hashlib
import json
import sqlite3
import zlib
from collections.abc import Iterable, Sequence
from dataclasses import astuple, dataclass
from pathlib import Path
from typing import Any

from mlncla.errors import MlnclaError
from mlncla.knowledge.knowledge_list import KnowledgeList
from mlncla.store.deltas import apply_delta
from mlncla.store.errors import KnowledgeBaseDamagedError, damaged
from mlncla.store.serialize import knowledge_from_json

__all__ = [
    "COLUMNS",
    "INSERT",
    "StoredStep",
    "meta_checksum",
    "pack",
    "read_step",
    "read_steps",
    "row_checksum",
    "unpack",
]

COLUMNS = "number, created, kind, inputs, report, knowledge, base, depth, checksum"
INSERT = f"INSERT INTO steps ({COLUMNS}) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)"

# What a decoder may raise on bytes that are not what was written: zlib and JSON errors
# (ValueError), and missing or mistyped fields while rebuilding the knowledge.
_UNDECODABLE = (zlib.error, ValueError, KeyError, TypeError, IndexError, AttributeError)


def pack(data: Any) -> bytes:
    """``data`` as zlib-compressed JSON (UTF-8), the stored form of a report or snapshot."""
    return zlib.compress(json.dumps(data).encode("utf-8"), 6)


def unpack(value: str | bytes) -> Any:
    """A stored report or snapshot: compressed (version 3 on) or JSON text (before)."""
    return json.loads(zlib.decompress(value) if isinstance(value, bytes) else value)


def _feed(digest: Any, value: object) -> None:
    if value is None:
        digest.update(b"n;")
    elif isinstance(value, int):
        digest.update(b"i%d;" % value)
    elif isinstance(value, float):
        digest.update(b"r" + repr(value).encode("ascii") + b";")
    elif isinstance(value, str):
        data = value.encode("utf-8", "surrogatepass")
        digest.update(b"t%d:" % len(data) + data)
    elif isinstance(value, bytes):
        digest.update(b"b%d:" % len(value) + value)
    else:  # SQLite returns only the five types above
        raise TypeError(f"cannot checksum a {type(value).__name__}")


def row_checksum(values: Iterable[object]) -> str:
    """SHA-256 (hex) of a row's stored values, each with its type and length."""
    digest = hashlib.sha256()
    for value in values:
        _feed(digest, value)
    return digest.hexdigest()


def meta_checksum(pairs: Iterable[tuple[str, str]]) -> str:
    """The checksum of the ``meta`` table: of its ``(key, value)`` pairs, sorted, except
    the ``checksum`` row itself."""
    return row_checksum(v for pair in sorted(p for p in pairs if p[0] != "checksum") for v in pair)


@dataclass(frozen=True, slots=True)
class StoredStep:
    """One row of ``steps``, as stored."""

    number: int
    created: str
    kind: str
    inputs: str
    report: str | bytes
    knowledge: str | bytes
    base: int | None
    depth: int
    checksum: str

    def values(self) -> tuple[object, ...]:
        """Every column but the checksum, as stored."""
        return astuple(self)[:-1]

    def verified(self, path: Path) -> StoredStep:
        """This row, if its checksum matches.

        Raises
        ------
        KnowledgeBaseDamagedError
            If it does not (or the row has a field of the wrong type).
        """
        try:
            expected = row_checksum(self.values())
        except TypeError as error:
            raise damaged(
                path, f"step {self.number}", f"a column has a wrong type ({error})"
            ) from error
        if expected != self.checksum:
            raise damaged(
                path,
                f"step {self.number}",
                "checksum mismatch (the stored row is not what was written: "
                f"SHA-256 {expected[:16]}..., recorded {str(self.checksum)[:16]}...)",
            )
        return self

    def decode(self, path: Path, column: str) -> Any:
        """The JSON data of ``column`` (``inputs``, ``report`` or ``knowledge``)."""
        try:
            value = getattr(self, column)
            return json.loads(value) if column == "inputs" else unpack(value)
        except _UNDECODABLE as error:
            raise damaged(
                path, f"step {self.number}", f"its {column} does not decode ({error})"
            ) from error

    def decompress(self, path: Path) -> None:
        """Check that the compressed report and knowledge decompress (zlib checks its own
        Adler-32 of the data): the cheap half of :meth:`decode`, without the JSON parse,
        which every reader of the data does anyway (with the same typed errors)."""
        for column in ("report", "knowledge"):
            value = getattr(self, column)
            if not isinstance(value, bytes):
                continue
            try:
                zlib.decompress(value)
            except zlib.error as error:
                raise damaged(
                    path, f"step {self.number}", f"its {column} does not decode ({error})"
                ) from error

    def rebuild(self, path: Path, base: KnowledgeList | None) -> KnowledgeList:
        """This step's knowledge: its snapshot, or its delta applied to ``base`` (its base
        step's knowledge; None for a snapshot)."""
        data = self.decode(path, "knowledge")
        what = "snapshot" if base is None else f"delta on step {self.base}"
        try:
            return knowledge_from_json(data) if base is None else apply_delta(base, data)
        except KnowledgeBaseDamagedError:
            raise
        except (*_UNDECODABLE, MlnclaError) as error:
            raise damaged(
                path, f"step {self.number}", f"its knowledge ({what}) does not rebuild ({error})"
            ) from error


def _step(path: Path, row: Sequence[Any]) -> StoredStep:
    if len(row) != 9:
        raise damaged(path, f"step {row[0]}", f"{len(row)} columns instead of 9")
    return StoredStep(*row)


def read_step(connection: sqlite3.Connection, path: Path, number: int) -> StoredStep | None:
    """Step ``number`` as stored, its checksum verified (None if there is no such step)."""
    row = connection.execute(f"SELECT {COLUMNS} FROM steps WHERE number = ?", (number,)).fetchone()
    return None if row is None else _step(path, row).verified(path)


def read_steps(
    connection: sqlite3.Connection, path: Path, offset: int, limit: int | None
) -> list[StoredStep]:
    """Steps from ``offset`` in order, at most ``limit`` of them, their checksums verified."""
    rows = connection.execute(
        f"SELECT {COLUMNS} FROM steps WHERE number >= ? ORDER BY number LIMIT ?",
        (offset, -1 if limit is None else limit),
    ).fetchall()
    return [_step(path, row).verified(path) for row in rows]
