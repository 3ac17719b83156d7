"""The persistent knowledge base: an SQLite file (WAL) holding every step's Knowledge List.

Schema (version 4)::

    meta(key, value)                     schema_version, created, config (JSON)
    steps(number, created, kind,         kind: init | learn | undo
          inputs, report, knowledge,     inputs: {name: sha256}; report, knowledge: JSON
          base, depth)                   (zlib); base: the step this one was computed from

A step's knowledge is stored as a *delta* against its base step (what the step changed,
:mod:`mlncla.store.deltas`), so a step's cost and size do not grow with the number of
objects seen; every ``StoreOptions.snapshot_interval`` steps (``depth`` counts the deltas
since the last one) and at step 0 it is a full snapshot, so reading any step applies at
most that many deltas.

Steps are serialisable. A learning step is computed in memory from its *base* step (the
last one when it starts), then written in one ``BEGIN IMMEDIATE`` transaction that first
checks that the base is still the last step. If another writer got there first, the step
is recomputed on the new last step (``StoreOptions.retries`` times; the last time while
holding the write lock, so it cannot lose again), or, with ``retries=0`` or a pinned
``base``, fails with :class:`StepConflictError`. Nothing is ever overwritten: the
knowledge after step n is always step n-1's (or its base's) knowledge plus step n's input.

An error or a kill at any point leaves the previous state; ``undo`` appends a step that
restores an earlier one (history is never rewritten). A :class:`KnowledgeBase` may be
shared between threads: each thread reads and writes through its own connection.
"""

from __future__ import annotations

import hashlib
import json
import logging
import sqlite3
import threading
import time
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from mlncla.knowledge.knowledge_list import KnowledgeList
from mlncla.knowledge.learner import CumulativeLearner, LearnerConfig, learning_step
from mlncla.model.evidence import Database
from mlncla.model.mln import MLN
from mlncla.store.connections import Connections, StoreHooks, StoreOptions
from mlncla.store.deltas import apply_delta, knowledge_delta
from mlncla.store.errors import KnowledgeBaseError, StepConflictError, storage_error
from mlncla.store.serialize import knowledge_from_json, knowledge_to_json

__all__ = ["SCHEMA_VERSION", "HistoryEntry", "KnowledgeBase", "digest"]

log = logging.getLogger(__name__)

SCHEMA_VERSION = 4
_CACHED_STEPS = 4

_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE steps (
    number INTEGER PRIMARY KEY,
    created TEXT NOT NULL,
    kind TEXT NOT NULL,
    inputs TEXT NOT NULL,
    report TEXT NOT NULL,
    knowledge TEXT NOT NULL,
    base INTEGER,
    depth INTEGER NOT NULL DEFAULT 0
);
"""
# Version 1 had no base column; every step's base was the step before it. Version 2
# stored reports and knowledge as JSON text; version 3 stores them zlib-compressed (a
# step's full report and snapshot shrink from about 480 KB to 30 KB), and reads both.
# Version 4 adds deltas: older steps are all snapshots (depth 0).
_TO_4 = (
    "ALTER TABLE steps ADD COLUMN depth INTEGER NOT NULL DEFAULT 0",
    "UPDATE meta SET value = '4' WHERE key = 'schema_version'",
)
_MIGRATE = {
    "1": (
        "ALTER TABLE steps ADD COLUMN base INTEGER",
        "UPDATE steps SET base = number - 1 WHERE number > 0",
        *_TO_4,
    ),
    "2": _TO_4,
    "3": _TO_4,
}


def _pack(data: Any) -> bytes:
    return zlib.compress(json.dumps(data).encode("utf-8"), 6)


def _unpack(value: str | bytes) -> Any:
    """A stored report or snapshot: compressed (version 3) or JSON text (before)."""
    return json.loads(zlib.decompress(value) if isinstance(value, bytes) else value)


_INSERT = (
    "INSERT INTO steps (number, created, kind, inputs, report, knowledge, base, depth) "
    "VALUES (?, ?, ?, ?, ?, ?, ?, ?)"
)

# A step's computation: the base knowledge -> (report, new knowledge).
_Compute = Callable[[KnowledgeList], tuple[dict[str, Any], KnowledgeList]]


def digest(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class HistoryEntry:
    number: int
    created: str
    kind: str
    inputs: dict[str, str]
    report: dict[str, Any]
    base: int | None = None


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _last_step(connection: sqlite3.Connection) -> int:
    (number,) = connection.execute("SELECT MAX(number) FROM steps").fetchone()
    return int(number)


class KnowledgeBase:
    """A knowledge base on disk. Create with :meth:`create`, open with :meth:`open`.

    >>> import tempfile
    >>> from mlncla.syntax import parse_database, parse_mln
    >>> mln = parse_mln("Shape(object, shape)\\nAff(object, action)\\nShape(o, +s) => Aff(o, +a)")
    >>> folder = tempfile.mkdtemp()
    >>> with KnowledgeBase.create(f"{folder}/robot.kb", mln, LearnerConfig(query=("Aff",))) as kb:
    ...     report = kb.learn(databases=[parse_database("Shape(Ball, Round)\\nAff(Ball, Throw)")])
    ...     report["step"], report["base"], [e.kind for e in kb.history()]
    (1, 0, ['init', 'learn'])
    """

    def __init__(
        self,
        path: Path,
        *,
        options: StoreOptions | None = None,
        hooks: StoreHooks | None = None,
    ) -> None:
        self.path = path
        self.options = options or StoreOptions()
        self._hooks = hooks or StoreHooks()
        self._connections = Connections(path, self.options, self._hooks)
        self._lock = threading.Lock()
        self._cache: dict[int, KnowledgeList] = {}
        self._config: LearnerConfig | None = None

    # -- lifecycle ---------------------------------------------------------------------
    @classmethod
    def create(
        cls,
        path: str | Path,
        mln: MLN,
        config: LearnerConfig | None = None,
        *,
        options: StoreOptions | None = None,
        hooks: StoreHooks | None = None,
    ) -> KnowledgeBase:
        """A new knowledge base holding ``mln`` as step 0.

        Raises
        ------
        KnowledgeBaseError
            If ``path`` exists, or cannot be written (a typed subclass says why).
        """
        path = Path(path)
        if path.exists():
            raise KnowledgeBaseError(
                f"{path} already exists", hint="choose another path, or delete the old file"
            )
        config = config or LearnerConfig()
        knowledge = KnowledgeList.from_mln(mln, config.strategy_object)
        kb = cls(path, options=options, hooks=hooks)
        try:
            connections = kb._connections
            with connections.guard("creating the knowledge base"):
                connections.get().execute("PRAGMA journal_mode=WAL")
            with connections.write("creating the knowledge base") as connection:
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
                    _INSERT,
                    (
                        0,
                        _now(),
                        "init",
                        "{}",
                        _pack({"templates": len(mln.templates)}),
                        _pack(knowledge_to_json(knowledge)),
                        None,
                        0,
                    ),
                )
        except BaseException:
            kb.close()
            for suffix in ("", "-wal", "-shm", "-journal"):
                Path(f"{path}{suffix}").unlink(missing_ok=True)
            raise
        return kb

    @classmethod
    def open(
        cls,
        path: str | Path,
        *,
        options: StoreOptions | None = None,
        hooks: StoreHooks | None = None,
    ) -> KnowledgeBase:
        """Open an existing knowledge base (its schema version is checked; a version-1
        file is upgraded in place).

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
        kb = cls(path, options=options, hooks=hooks)
        try:
            kb._check_schema()
        except BaseException:
            kb.close()
            raise
        return kb

    def _check_schema(self) -> None:
        connections = self._connections
        try:
            row = (
                connections.get()
                .execute("SELECT value FROM meta WHERE key = 'schema_version'")
                .fetchone()
            )
        except sqlite3.DatabaseError as error:
            name = getattr(error, "sqlite_errorname", "")
            if name.startswith(("SQLITE_BUSY", "SQLITE_LOCKED", "SQLITE_CANTOPEN", "SQLITE_IOERR")):
                raise storage_error(self.path, "opening the knowledge base", error) from error
            raise KnowledgeBaseError(
                f"{self.path} is not an mlncla knowledge base",
                hint="check the path; knowledge bases are made by 'mlncla kb init'",
            ) from None
        found = None if row is None else row[0]
        if found in _MIGRATE:
            what = f"upgrading the knowledge base to schema version {SCHEMA_VERSION}"
            with connections.write(what) as db:
                version = db.execute(
                    "SELECT value FROM meta WHERE key = 'schema_version'"
                ).fetchone()[0]
                for statement in _MIGRATE.get(version, ()):
                    db.execute(statement)
            log.info("%s upgraded to schema version %d", self.path, SCHEMA_VERSION)
        elif found != str(SCHEMA_VERSION):
            raise KnowledgeBaseError(
                f"{self.path} has schema version {found}, this mlncla reads version "
                f"{SCHEMA_VERSION}",
                hint="use the mlncla version that wrote it, or export and re-create the KB",
            )

    def close(self) -> None:
        self._connections.close()

    def __enter__(self) -> KnowledgeBase:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- state -------------------------------------------------------------------------
    @property
    def config(self) -> LearnerConfig:
        if self._config is None:
            with self._connections.guard("reading the configuration"):
                (text,) = (
                    self._connections.get()
                    .execute("SELECT value FROM meta WHERE key = 'config'")
                    .fetchone()
                )
            self._config = LearnerConfig.from_stored(json.loads(text))
        return self._config

    @property
    def step(self) -> int:
        """The number of the last step."""
        with self._connections.guard("reading the last step"):
            return _last_step(self._connections.get())

    def knowledge(self, step: int | None = None) -> KnowledgeList:
        """The Knowledge List after ``step`` (default: the last step)."""
        return self.snapshot(step)[1]

    def snapshot(self, step: int | None = None) -> tuple[int, KnowledgeList]:
        """``(number, knowledge)`` of one step (default: the last), read consistently:
        a step's knowledge never changes once it is committed."""
        with self._connections.guard("reading the knowledge"):
            connection = self._connections.get()
            number = _last_step(connection) if step is None else step
            # Walk back to a snapshot (or a step in memory), then apply the deltas forward.
            pending: list[Any] = []
            wanted = number
            while True:
                with self._lock:
                    known = self._cache.get(wanted)
                if known is not None:
                    break
                row = connection.execute(
                    "SELECT knowledge, base, depth FROM steps WHERE number = ?", (wanted,)
                ).fetchone()
                if row is None:
                    raise KnowledgeBaseError(
                        f"no step {number} in {self.path} (last: {_last_step(connection)})"
                    )
                pending.append(row[0])
                if row[2] == 0:
                    break
                wanted = int(row[1])
        if known is None:
            known = knowledge_from_json(_unpack(pending.pop()))
        while pending:
            known = apply_delta(known, _unpack(pending.pop()))
        self._remember(number, known)
        return number, known

    def _remember(self, number: int, knowledge: KnowledgeList) -> None:
        with self._lock:
            self._cache[number] = knowledge
            while len(self._cache) > _CACHED_STEPS:
                del self._cache[min(self._cache)]

    def learner(self) -> CumulativeLearner:
        return CumulativeLearner(self.knowledge(), self.config)

    def history(self, offset: int = 0, limit: int | None = None) -> list[HistoryEntry]:
        """The steps in order, from step ``offset``, at most ``limit`` of them."""
        with self._connections.guard("reading the history"):
            rows = (
                self._connections.get()
                .execute(
                    "SELECT number, created, kind, inputs, report, base FROM steps "
                    "WHERE number >= ? ORDER BY number LIMIT ?",
                    (offset, -1 if limit is None else limit),
                )
                .fetchall()
            )
        return [
            HistoryEntry(int(n), created, kind, json.loads(inputs), _unpack(report), base)
            for n, created, kind, inputs, report, base in rows
        ]

    # -- changes -----------------------------------------------------------------------
    def learn(
        self,
        mln: MLN | None = None,
        databases: Sequence[Database] = (),
        *,
        inputs: Mapping[str, str] | None = None,
        base: int | None = None,
    ) -> dict[str, Any]:
        """One learning step, stored atomically; returns its report as JSON data, with the
        ``step`` it was stored as and the ``base`` step it was computed from.

        ``inputs`` maps input names (file names) to their text, hashed into the history.
        ``base`` pins the base step: if it is not the last step when the step is written,
        :class:`StepConflictError` is raised instead of recomputing.

        Raises
        ------
        MlnclaError
            Bad input (nothing is written).
        StepConflictError
            The base step was overtaken and may not be recomputed.
        KnowledgeBaseError
            The file cannot be written (a typed subclass says why; nothing is written).
        """
        config = self.config
        databases = list(databases)

        def compute(knowledge: KnowledgeList) -> tuple[dict[str, Any], KnowledgeList]:
            started = time.perf_counter()
            new, report = learning_step(knowledge, config, mln, databases)
            data = report.to_json()
            data["wall_time"] = time.perf_counter() - started
            return data, new

        hashes = {name: digest(text) for name, text in (inputs or {}).items()}
        number, stored_base, data = self._append("learn", hashes, compute, base)
        return {**data, "step": number, "base": stored_base}

    def undo(self, to: int, *, base: int | None = None) -> int:
        """Restore the state after step ``to`` (recorded as a new step); returns its number.

        Raises
        ------
        KnowledgeBaseError
            If there is no step ``to``.
        StepConflictError
            If ``base`` is given and is no longer the last step.
        """
        last = self.step
        if not 0 <= to <= last:
            raise KnowledgeBaseError(
                f"no step {to} to undo to (steps 0..{last})",
                hint="see the step numbers with 'mlncla kb history'",
            )
        restored = self.knowledge(to)
        number, _, _ = self._append("undo", {}, lambda _: ({"to": to}, restored), base, retries=1)
        return number

    def _append(
        self,
        kind: str,
        inputs: dict[str, str],
        compute: _Compute,
        pinned: int | None,
        retries: int | None = None,
    ) -> tuple[int, int, dict[str, Any]]:
        """Compute a step on its base and append it if the base is still the last step."""
        retries = self.options.retries if retries is None else retries
        if pinned is not None:
            retries = 0
        for attempt in range(retries + 1):
            if attempt > 0 and attempt == retries:
                # The last chance: compute while holding the write lock, so no one can
                # overtake us (other writers wait up to StoreOptions.timeout).
                with self._connections.write(f"writing a {kind} step") as connection:
                    base = _last_step(connection)
                    before = self.knowledge(base)
                    report, knowledge = compute(before)
                    stored = self._encode(base, before, knowledge)
                    self._insert(connection, kind, inputs, report, stored, base)
                return self._committed(base, knowledge, report)
            base = self.step if pinned is None else pinned
            if pinned is not None and base != self.step:
                raise self._conflict(kind, base, self.step)
            before = self.knowledge(base)
            report, knowledge = compute(before)
            stored = self._encode(base, before, knowledge)
            with self._connections.write(f"writing a {kind} step") as connection:
                last = _last_step(connection)
                if last == base:
                    self._insert(connection, kind, inputs, report, stored, base)
            if last == base:  # committed (a failed commit raised)
                return self._committed(base, knowledge, report)
            log.info("%s step on base %d overtaken by step %d; recomputing", kind, base, last)
        raise self._conflict(kind, base, last)

    def _encode(
        self, base: int, before: KnowledgeList, knowledge: KnowledgeList
    ) -> tuple[bytes, int]:
        """A step's knowledge as stored: a delta against its base, or a full snapshot
        every ``snapshot_interval`` steps; with its depth (deltas since a snapshot)."""
        with self._connections.guard("reading the knowledge"):
            row = (
                self._connections.get()
                .execute("SELECT depth FROM steps WHERE number = ?", (base,))
                .fetchone()
            )
        depth = (0 if row is None else int(row[0])) + 1
        if depth >= self.options.snapshot_interval:
            return _pack(knowledge_to_json(knowledge)), 0
        return _pack(knowledge_delta(before, knowledge)), depth

    def _insert(
        self,
        connection: sqlite3.Connection,
        kind: str,
        inputs: dict[str, str],
        report: dict[str, Any],
        stored: tuple[bytes, int],
        base: int,
    ) -> None:
        number = base + 1
        blob, depth = stored
        connection.execute(
            _INSERT,
            (number, _now(), kind, json.dumps(inputs), _pack(report), blob, base, depth),
        )
        if self._hooks.before_commit is not None:
            self._hooks.before_commit(number)

    def _committed(
        self, base: int, knowledge: KnowledgeList, report: dict[str, Any]
    ) -> tuple[int, int, dict[str, Any]]:
        """Remember a step's knowledge, only once it is committed."""
        self._remember(base + 1, knowledge)
        return base + 1, base, report

    def _conflict(self, kind: str, base: int, last: int) -> StepConflictError:
        return StepConflictError(
            f"{self.path}: the {kind} step was computed on step {base}, but step {last} is "
            "now the last one (another writer got there first); nothing was written",
            hint="send the step again on the new state (or allow retries: "
            "StoreOptions(retries=...))",
        )
