"""Appending a step to a knowledge base: serialisable, recomputed when overtaken.

A step is computed in memory on its *base* step (the last one when it starts), then
written in one ``BEGIN IMMEDIATE`` transaction that first checks that the base is still
the last step; see :mod:`mlncla.store.knowledge_base`.
"""

from __future__ import annotations

import contextlib
import json
import logging
import sqlite3
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from mlncla.knowledge.knowledge_list import KnowledgeList
from mlncla.store.connections import Connections, StoreHooks, StoreOptions
from mlncla.store.deltas import knowledge_delta
from mlncla.store.errors import StepConflictError
from mlncla.store.rows import INSERT, pack, read_step, row_checksum
from mlncla.store.serialize import knowledge_to_json

__all__ = ["StepWriting", "last_step", "now"]

log = logging.getLogger(__name__)

# A step's computation: the base knowledge -> (report, new knowledge).
_Compute = Callable[[KnowledgeList], tuple[dict[str, Any], KnowledgeList]]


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


def now() -> str:
    """The time, as steps record it (ISO 8601, UTC, seconds)."""
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def last_step(connection: sqlite3.Connection) -> int:
    """The number of the last step."""
    (number,) = connection.execute("SELECT MAX(number) FROM steps").fetchone()
    return int(number)


class StepWriting(ABC):
    """How :class:`~mlncla.store.KnowledgeBase` appends steps (a base class of it)."""

    path: Path
    options: StoreOptions
    _hooks: StoreHooks
    _connections: Connections

    @property
    @abstractmethod
    def step(self) -> int:
        """The number of the last step (provided by the knowledge base)."""
        ...

    @abstractmethod
    def knowledge(self, step: int | None = None) -> KnowledgeList:
        """The Knowledge List after ``step`` (default: the last step; provided by the knowledge
        base)."""
        ...

    @abstractmethod
    def _remember(self, number: int, knowledge: KnowledgeList) -> None: ...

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
                    base = last_step(connection)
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
                last = last_step(connection)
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
        values = (number, now(), kind, json.dumps(inputs), pack(report), blob, base, depth)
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
