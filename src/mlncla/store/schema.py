"""The knowledge base's tables, in-place upgrades of older files, and the checks on opening.

Schema (version 6)::

    meta(key, value)                     schema_version, created, config (JSON), checksum
    steps(number, created, kind,         kind: init | learn | undo
          inputs, report, knowledge,     inputs: {name: sha256}; report, knowledge: JSON
          base, depth, checksum)         (zlib); base: the step this one was computed from;
                                         checksum: SHA-256 of the row (store.rows)

Opening a file runs SQLite's ``PRAGMA quick_check`` (the b-trees and their pages are
sound: a truncated or overwritten page is found here), checks the ``meta`` table's checksum
and the last step's, and decompresses the last step (:func:`check_file`). Older steps are
checked whenever they are read, and all of them by ``mlncla kb verify``.
"""

from __future__ import annotations

import logging
import sqlite3
from pathlib import Path

from mlncla.store.connections import Connections
from mlncla.store.errors import KnowledgeBaseError, damaged, truncation_note
from mlncla.store.rows import COLUMNS, StoredStep, meta_checksum, read_step, row_checksum

__all__ = [
    "CHECKSUMMED_FROM",
    "SCHEMA",
    "SCHEMA_VERSION",
    "check_file",
    "quick_check",
    "read_meta",
    "tables",
    "write_meta_checksum",
]

log = logging.getLogger(__name__)

SCHEMA_VERSION = 6

SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE steps (
    number INTEGER PRIMARY KEY,
    created TEXT NOT NULL,
    kind TEXT NOT NULL,
    inputs TEXT NOT NULL,
    report TEXT NOT NULL,
    knowledge TEXT NOT NULL,
    base INTEGER,
    depth INTEGER NOT NULL DEFAULT 0,
    checksum TEXT NOT NULL
);
"""
# Version 1 had no base column; every step's base was the step before it. Version 2
# stored reports and knowledge as JSON text; version 3 stores them zlib-compressed (a
# step's full report and snapshot shrink from about 480 KB to 30 KB), and reads both.
# Version 4 adds deltas: older steps are all snapshots (depth 0). Version 5 adds the
# checksums, computed on upgrade (_seal). Version 6 stores AdaGrad's sums of squared
# gradients in the triplets (a sixth entry, store.serialize): the tables are unchanged,
# and a version-5 file reads as it is, but a reader of version 5 would drop the sums (and
# a kept accumulator with them) on its next step, so it must refuse the file.
_TO_4 = ("ALTER TABLE steps ADD COLUMN depth INTEGER NOT NULL DEFAULT 0",)
_TO_5 = ("ALTER TABLE steps ADD COLUMN checksum TEXT NOT NULL DEFAULT ''",)
_MIGRATE = {
    "1": (
        "ALTER TABLE steps ADD COLUMN base INTEGER",
        "UPDATE steps SET base = number - 1 WHERE number > 0",
        *_TO_4,
        *_TO_5,
    ),
    "2": (*_TO_4, *_TO_5),
    "3": (*_TO_4, *_TO_5),
    "4": _TO_5,
    "5": (),
}
CHECKSUMMED_FROM = 5  # the first version whose rows carry checksums


def read_meta(connection: sqlite3.Connection) -> dict[str, str]:
    """The ``meta`` table as a dict of key to value."""
    return {str(k): v for k, v in connection.execute("SELECT key, value FROM meta").fetchall()}


def write_meta_checksum(connection: sqlite3.Connection) -> None:
    """Store the checksum of the ``meta`` table (:func:`meta_checksum`) in its ``checksum`` row."""
    checksum = meta_checksum(read_meta(connection).items())
    connection.execute("INSERT OR REPLACE INTO meta VALUES ('checksum', ?)", (checksum,))


def _seal(connection: sqlite3.Connection, path: Path) -> None:
    """Checksum every row of a file upgraded from version 4 or older.

    The checksums of an upgraded file's old rows vouch for them from the moment of the
    upgrade only: damage done before it is sealed in. So each row is first decoded (its
    report, inputs and knowledge parse as JSON); a row that does not stops the upgrade,
    which is rolled back.
    """
    numbers = [n for (n,) in connection.execute("SELECT number FROM steps ORDER BY number")]
    for number in numbers:
        row = StoredStep(
            *connection.execute(
                f"SELECT {COLUMNS} FROM steps WHERE number = ?", (number,)
            ).fetchone()
        )
        for column in ("inputs", "report", "knowledge"):
            row.decode(path, column)
        connection.execute(
            "UPDATE steps SET checksum = ? WHERE number = ?", (row_checksum(row.values()), number)
        )
    connection.execute(
        "UPDATE meta SET value = ? WHERE key = 'schema_version'", (str(SCHEMA_VERSION),)
    )
    write_meta_checksum(connection)


def quick_check(connection: sqlite3.Connection, path: Path, table: str | None = None) -> None:
    """SQLite's ``PRAGMA quick_check``: every b-tree page of the file (or of ``table``) is
    well formed.

    Raises
    ------
    KnowledgeBaseDamagedError
        With SQLite's first findings, if it is not.
    """
    pragma = "PRAGMA quick_check(4)" if table is None else f"PRAGMA quick_check({table})"
    rows = [str(message) for (message,) in connection.execute(pragma)]
    if rows != ["ok"]:
        lines = [line for row in rows for line in row.splitlines() if not line.startswith("***")]
        more = f" (and {len(lines) - 3} more)" if len(lines) > 3 else ""
        raise damaged(
            path,
            "the SQLite file",
            f"SQLite's quick check reports: {'; '.join(lines[:3])}{more}{truncation_note(path)}",
        )


def tables(connection: sqlite3.Connection) -> set[str]:
    """The names of the file's tables."""
    rows = connection.execute("SELECT name FROM sqlite_master WHERE type = 'table'")
    return {str(name) for (name,) in rows}


def check_file(connections: Connections) -> None:
    """The checks on opening (see the module), upgrading an older file in place.

    Raises
    ------
    KnowledgeBaseError
        Not a knowledge base, or of an unsupported schema version.
    KnowledgeBaseDamagedError
        The file fails a check; the message names the part and what failed.
    """
    path = connections.path
    size = path.stat().st_size
    if size == 0:
        raise damaged(path, "the file", "it is empty (0 bytes): truncated, or never written")
    wal = Path(f"{path}-wal")
    # Without a -wal file, a file shorter than its header says was cut short. (With one,
    # a checkpoint cut short by a crash leaves the same, and the -wal file mends it.)
    note = "" if wal.exists() and wal.stat().st_size > 0 else truncation_note(path)
    if note:
        raise damaged(path, "the SQLite file", note.removeprefix("; "))
    with connections.guard("opening the knowledge base"):
        connection = connections.get()
        if size <= connections.options.quick_check_bytes:
            quick_check(connection, path)
        else:  # bounded: see StoreOptions.quick_check_bytes
            quick_check(connection, path, table="meta")
        found_tables = tables(connection)
        if not found_tables & {"meta", "steps"}:
            raise KnowledgeBaseError(
                f"{path} is not an mlncla knowledge base (an SQLite file without its tables)",
                hint="check the path; knowledge bases are made by 'mlncla kb init'",
            )
        for table in sorted({"meta", "steps"} - found_tables):
            raise damaged(path, f"table {table}", "missing")
        meta = read_meta(connection)
    found = meta.get("schema_version")
    if found in _MIGRATE:
        _upgrade(connections)
        with connections.guard("opening the knowledge base"):
            meta = read_meta(connections.get())
    elif found != str(SCHEMA_VERSION):
        if found is None or not found.isdigit():
            raise damaged(path, "the meta table", f"schema version {found!r}")
        raise KnowledgeBaseError(
            f"{path} has schema version {found}, this mlncla reads version {SCHEMA_VERSION}",
            hint="use the mlncla version that wrote it, or export and re-create the KB",
        )
    if meta.get("checksum") != meta_checksum(meta.items()):
        raise damaged(path, "the meta table (schema version, configuration)", "checksum mismatch")
    with connections.guard("opening the knowledge base"):
        connection = connections.get()
        (last,) = connection.execute("SELECT MAX(number) FROM steps").fetchone()
        if not isinstance(last, int):
            raise damaged(path, "table steps", "it holds no step (not even step 0)")
        row = read_step(connection, path, last)
    assert row is not None  # the last step exists
    # Decompressed, not parsed: parsing the last step's report and knowledge would cost
    # 10-50 ms, and every command that reads them parses them anyway (benchmarks/
    # bench_kb_scale.py measures the open).
    row.decode(path, "inputs")
    row.decompress(path)


def _upgrade(connections: Connections) -> None:
    what = f"upgrading the knowledge base to schema version {SCHEMA_VERSION}"
    with connections.write(what) as connection:
        # Another process may have upgraded it since we looked.
        version = read_meta(connection).get("schema_version")
        for statement in _MIGRATE.get(str(version), ()):
            connection.execute(statement)
        if version in _MIGRATE and int(version) < CHECKSUMMED_FROM:
            _seal(connection, connections.path)
        elif version in _MIGRATE:  # its rows are checksummed already: only the version
            connection.execute(
                "UPDATE meta SET value = ? WHERE key = 'schema_version'", (str(SCHEMA_VERSION),)
            )
            write_meta_checksum(connection)
    log.info("%s upgraded to schema version %d", connections.path, SCHEMA_VERSION)
