"""The persistent knowledge base: an SQLite file (WAL) holding every step's Knowledge List.

Schema (version 1)::

    meta(key, value)                     schema_version, created, config (JSON)
    steps(number, created, kind,         kind: init | learn | undo
          inputs, report, knowledge)     inputs: {name: sha256}; report and knowledge: JSON

A learning step is computed in memory first and then written in one transaction, so an
error or a kill at any point leaves the previous state; ``undo`` appends a step that
restores an earlier one (history is never rewritten).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import sqlite3
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from mlncla.errors import MlnclaError
from mlncla.knowledge.knowledge_list import KnowledgeList
from mlncla.knowledge.learner import CumulativeLearner, LearnerConfig, learning_step
from mlncla.model.evidence import Database
from mlncla.model.mln import MLN
from mlncla.store.serialize import knowledge_from_json, knowledge_to_json

__all__ = ["SCHEMA_VERSION", "HistoryEntry", "KnowledgeBase", "KnowledgeBaseError", "digest"]

log = logging.getLogger(__name__)

SCHEMA_VERSION = 1
_PAUSE = "MLNCLA_PAUSE_BEFORE_COMMIT"  # seconds; lets tests kill a step mid-transaction

_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE steps (
    number INTEGER PRIMARY KEY,
    created TEXT NOT NULL,
    kind TEXT NOT NULL,
    inputs TEXT NOT NULL,
    report TEXT NOT NULL,
    knowledge TEXT NOT NULL
);
"""


class KnowledgeBaseError(MlnclaError, OSError):
    """The knowledge base file is missing, not a knowledge base, or of another version."""


def digest(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class HistoryEntry:
    number: int
    created: str
    kind: str
    inputs: dict[str, str]
    report: dict[str, Any]


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


class KnowledgeBase:
    """A knowledge base on disk. Create with :meth:`create`, open with :meth:`open`."""

    def __init__(self, path: Path, connection: sqlite3.Connection) -> None:
        self.path = path
        self._db = connection
        self._cached: tuple[int, KnowledgeList] | None = None  # (step, its knowledge)

    # -- lifecycle ---------------------------------------------------------------------
    @classmethod
    def create(
        cls, path: str | Path, mln: MLN, config: LearnerConfig | None = None
    ) -> KnowledgeBase:
        """A new knowledge base holding ``mln`` as step 0.

        Raises
        ------
        KnowledgeBaseError
            If ``path`` exists.
        """
        path = Path(path)
        if path.exists():
            raise KnowledgeBaseError(
                f"{path} already exists", hint="choose another path, or delete the old file"
            )
        config = config or LearnerConfig()
        knowledge = KnowledgeList.from_mln(mln, config.strategy_object)
        connection = sqlite3.connect(path, isolation_level=None)
        try:
            connection.execute("PRAGMA journal_mode=WAL")
            with _transaction(connection):
                for statement in _SCHEMA.split(";"):
                    if statement.strip():
                        connection.execute(statement)
                connection.executemany(
                    "INSERT INTO meta VALUES (?, ?)",
                    [
                        ("schema_version", str(SCHEMA_VERSION)),
                        ("created", _now()),
                        ("config", json.dumps(asdict(config))),
                    ],
                )
                connection.execute(
                    "INSERT INTO steps VALUES (0, ?, 'init', '{}', ?, ?)",
                    (
                        _now(),
                        json.dumps({"templates": len(mln.templates)}),
                        json.dumps(knowledge_to_json(knowledge)),
                    ),
                )
        except BaseException:
            connection.close()
            path.unlink(missing_ok=True)
            raise
        return cls(path, connection)

    @classmethod
    def open(cls, path: str | Path) -> KnowledgeBase:
        """Open an existing knowledge base (its schema version is checked).

        Raises
        ------
        KnowledgeBaseError
            Missing file, not a knowledge base, or an unsupported schema version.
        """
        path = Path(path)
        if not path.is_file():
            raise KnowledgeBaseError(
                f"no knowledge base at {path}", hint="create one with 'mlncla kb init'"
            )
        connection = sqlite3.connect(path, isolation_level=None)
        try:
            row = connection.execute(
                "SELECT value FROM meta WHERE key = 'schema_version'"
            ).fetchone()
        except sqlite3.DatabaseError:
            connection.close()
            raise KnowledgeBaseError(
                f"{path} is not an mlncla knowledge base",
                hint="check the path; knowledge bases are made by 'mlncla kb init'",
            ) from None
        if row is None or row[0] != str(SCHEMA_VERSION):
            connection.close()
            found = None if row is None else row[0]
            raise KnowledgeBaseError(
                f"{path} has schema version {found}, this mlncla reads version {SCHEMA_VERSION}",
                hint="use the mlncla version that wrote it, or export and re-create the KB",
            )
        connection.execute("PRAGMA journal_mode=WAL")
        return cls(path, connection)

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> KnowledgeBase:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- state -------------------------------------------------------------------------
    @property
    def config(self) -> LearnerConfig:
        (text,) = self._db.execute("SELECT value FROM meta WHERE key = 'config'").fetchone()
        return LearnerConfig(**json.loads(text))

    @property
    def step(self) -> int:
        (number,) = self._db.execute("SELECT MAX(number) FROM steps").fetchone()
        return int(number)

    def knowledge(self, step: int | None = None) -> KnowledgeList:
        number = self.step if step is None else step
        if self._cached is not None and self._cached[0] == number:
            return self._cached[1]
        row = self._db.execute("SELECT knowledge FROM steps WHERE number = ?", (number,)).fetchone()
        if row is None:
            raise KnowledgeBaseError(f"no step {number} in {self.path} (last: {self.step})")
        knowledge = knowledge_from_json(json.loads(row[0]))
        self._cached = (number, knowledge)
        return knowledge

    def learner(self) -> CumulativeLearner:
        return CumulativeLearner(self.knowledge(), self.config)

    def history(self) -> list[HistoryEntry]:
        rows = self._db.execute(
            "SELECT number, created, kind, inputs, report FROM steps ORDER BY number"
        ).fetchall()
        return [
            HistoryEntry(int(n), created, kind, json.loads(inputs), json.loads(report))
            for n, created, kind, inputs, report in rows
        ]

    # -- changes -----------------------------------------------------------------------
    def learn(
        self,
        mln: MLN | None = None,
        databases: Sequence[Database] = (),
        *,
        inputs: Mapping[str, str] | None = None,
    ) -> dict[str, Any]:
        """One learning step, stored atomically; returns its report as JSON data.

        ``inputs`` maps input names (file names) to their text, hashed into the history.
        """
        started = time.perf_counter()
        knowledge, report = learning_step(self.knowledge(), self.config, mln, list(databases))
        data = report.to_json()
        data["wall_time"] = time.perf_counter() - started
        hashes = {name: digest(text) for name, text in (inputs or {}).items()}
        self._append("learn", hashes, data, knowledge)
        return data

    def undo(self, to: int) -> None:
        """Restore the state after step ``to`` (recorded as a new step)."""
        if not 0 <= to <= self.step:
            raise KnowledgeBaseError(f"no step {to} to undo to (steps 0..{self.step})")
        self._append("undo", {}, {"to": to}, self.knowledge(to))

    def _append(
        self, kind: str, inputs: dict[str, str], report: dict[str, Any], knowledge: KnowledgeList
    ) -> None:
        snapshot = json.dumps(knowledge_to_json(knowledge))
        with _transaction(self._db):
            self._db.execute(
                "INSERT INTO steps VALUES (?, ?, ?, ?, ?, ?)",
                (self.step + 1, _now(), kind, json.dumps(inputs), json.dumps(report), snapshot),
            )
            pause = float(os.environ.get(_PAUSE, "0") or 0)
            if pause > 0:
                log.warning("step %d written, pausing %.1f s before commit", self.step + 1, pause)
                time.sleep(pause)
        self._cached = (self.step, knowledge)


@contextmanager
def _transaction(connection: sqlite3.Connection) -> Iterator[None]:
    connection.execute("BEGIN IMMEDIATE")
    try:
        yield
    except BaseException:
        connection.execute("ROLLBACK")
        raise
    connection.execute("COMMIT")
