"""The persistent knowledge base: an SQLite file (WAL) holding every step's Knowledge List.

The tables, their upgrades and the checks on opening are in :mod:`mlncla.store.schema`;
a step's row and its checksum in :mod:`mlncla.store.rows`. A step's knowledge is stored as
a *delta* against its base step (what the step changed, :mod:`mlncla.store.deltas`), so a
step's cost and size do not grow with the number of objects seen; every
``StoreOptions.snapshot_interval`` steps (``depth`` counts the deltas since the last one)
and at step 0 it is a full snapshot, so reading any step applies at most that many deltas.

Integrity: every row read is checked against its checksum and decoded into typed errors
(:class:`~mlncla.store.errors.KnowledgeBaseDamagedError` naming the step), so a damaged
file gives an error, never an answer computed from what is left of it.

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

import contextlib
import hashlib
import json
import logging
import sqlite3
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from mlncla.errors import MlnclaError
from mlncla.knowledge.knowledge_list import KnowledgeList
from mlncla.knowledge.learner import CumulativeLearner, LearnerConfig, learning_step
from mlncla.model.evidence import Database
from mlncla.model.mln import MLN
from mlncla.store.connections import Connections, StoreHooks, StoreOptions
from mlncla.store.deltas import knowledge_delta
from mlncla.store.errors import KnowledgeBaseError, StepConflictError, damaged
from mlncla.store.rows import (
    INSERT,
    StoredStep,
    meta_checksum,
    pack,
    read_step,
    read_steps,
    row_checksum,
)
from mlncla.store.schema import (
    SCHEMA,
    SCHEMA_VERSION,
    check_file,
    read_meta,
    write_meta_checksum,
)
from mlncla.store.serialize import knowledge_to_json

__all__ = ["SCHEMA_VERSION", "HistoryEntry", "KnowledgeBase", "digest"]

log = logging.getLogger(__name__)

_CACHED_STEPS = 4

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


class _LockBudget:
    """The seconds a step may still wait for the write lock: ``StoreOptions.timeout`` for
    all its attempts together (the time spent computing the step does not count)."""

    def __init__(self, connections: Connections, seconds: float) -> None:
        self._connections = connections
        self._left = seconds

    @contextlib.contextmanager
    def write(self, what: str) -> Iterator[sqlite3.Connection]:
        started = time.monotonic()
        with self._connections.write(what, self._left) as connection:
            self._left -= time.monotonic() - started  # the lock is held from here on
            yield connection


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
                connections.get("creating the knowledge base").execute("PRAGMA journal_mode=WAL")
            with connections.write("creating the knowledge base") as connection:
                for statement in SCHEMA.split(";"):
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
                write_meta_checksum(connection)
                values = (
                    0,
                    _now(),
                    "init",
                    "{}",
                    pack({"templates": len(mln.templates)}),
                    pack(knowledge_to_json(knowledge)),
                    None,
                    0,
                )
                connection.execute(INSERT, (*values, row_checksum(values)))
        except BaseException:
            kb.close()
            for suffix in ("", "-wal", "-shm", "-journal"):
                # (On a read-only file system nothing was created, and unlink says so.)
                with contextlib.suppress(OSError):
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
        """Open an existing knowledge base: its schema version is checked (an older file
        is upgraded in place), SQLite's quick check runs, and the last step's checksum
        and encoding are verified (:func:`mlncla.store.schema.check_file`).

        Raises
        ------
        KnowledgeBaseError
            Missing file, not a knowledge base, or an unsupported schema version.
        KnowledgeBaseDamagedError
            The file is damaged (the message names the part and what failed).
        """
        path = Path(path)
        if not path.is_file():
            raise KnowledgeBaseError(
                f"no knowledge base at {path}", hint="create one with 'mlncla kb init'"
            )
        kb = cls(path, options=options, hooks=hooks)
        try:
            check_file(kb._connections)
        except BaseException:
            kb.close()
            raise
        return kb

    def close(self) -> None:
        self._connections.close()

    def __enter__(self) -> KnowledgeBase:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- state -------------------------------------------------------------------------
    @property
    def config(self) -> LearnerConfig:
        """The learning configuration stored at creation.

        Raises
        ------
        KnowledgeBaseDamagedError
            If the stored configuration no longer matches its checksum or does not parse.
        """
        if self._config is None:
            with self._connections.guard("reading the configuration"):
                meta = read_meta(self._connections.get())
            if meta.get("checksum") != meta_checksum(meta.items()):
                raise damaged(self.path, "the meta table (configuration)", "checksum mismatch")
            try:
                self._config = LearnerConfig.from_stored(json.loads(meta["config"]))
            except (KeyError, ValueError, TypeError, MlnclaError) as error:
                raise damaged(
                    self.path, "the configuration", f"it does not parse ({error})"
                ) from error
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
            pending: list[StoredStep] = []
            wanted = number
            while True:
                with self._lock:
                    known = self._cache.get(wanted)
                if known is not None:
                    break
                row = read_step(connection, self.path, wanted)
                if row is None and wanted == number:
                    raise KnowledgeBaseError(
                        f"no step {number} in {self.path} (last: {_last_step(connection)})"
                    )
                if row is None:
                    raise damaged(self.path, f"step {pending[-1].number}", "its base is missing")
                pending.append(row)
                if row.depth == 0:
                    break
                if not isinstance(row.base, int) or not 0 <= row.base < row.number:
                    raise damaged(self.path, f"step {row.number}", f"its base is {row.base!r}")
                wanted = row.base
        if known is None:
            known = pending.pop().rebuild(self.path, None)
        while pending:
            known = pending.pop().rebuild(self.path, known)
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
            rows = read_steps(self._connections.get(), self.path, offset, limit)
        return [
            HistoryEntry(
                row.number,
                row.created,
                row.kind,
                row.decode(self.path, "inputs"),
                row.decode(self.path, "report"),
                row.base,
            )
            for row in rows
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
        budget = _LockBudget(self._connections, self.options.timeout)
        for attempt in range(retries + 1):
            if attempt > 0 and attempt == retries:
                # The last chance: compute while holding the write lock, so no one can
                # overtake us (other writers wait up to StoreOptions.timeout).
                with budget.write(f"writing a {kind} step") as connection:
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
            with budget.write(f"writing a {kind} step") as connection:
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
            row = read_step(self._connections.get(), self.path, base)
        depth = (0 if row is None else row.depth) + 1
        if depth >= self.options.snapshot_interval:
            return pack(knowledge_to_json(knowledge)), 0
        return pack(knowledge_delta(before, knowledge)), depth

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
        values = (number, _now(), kind, json.dumps(inputs), pack(report), blob, base, depth)
        connection.execute(INSERT, (*values, row_checksum(values)))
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
