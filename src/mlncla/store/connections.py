"""SQLite connections for one knowledge base file: one per thread, typed errors, transactions.

Every thread gets its own connection (SQLite's own locking then serialises writers across
threads exactly as across processes, and WAL lets readers go on while one writes). Every
access runs under :meth:`Connections.guard`, which turns an ``sqlite3.Error`` into the
typed :class:`~mlncla.store.errors.KnowledgeBaseError` for it.
"""

from __future__ import annotations

import os
import sqlite3
import threading
import urllib.parse
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from mlncla.options import Integer, Real, validate
from mlncla.store.errors import KnowledgeBaseBusyError, KnowledgeBaseError, storage_error

__all__ = ["Connections", "StoreHooks", "StoreOptions"]


@dataclass(frozen=True, kw_only=True)
class StoreOptions:
    """How a knowledge base handles concurrent writers.

    retries
        How many times a step whose base step was overtaken by another writer is
        recomputed on the new last step. The last recomputation holds the write lock while
        it computes, so it cannot be overtaken. ``0``: an overtaken step fails with
        :class:`~mlncla.store.errors.StepConflictError` instead.
    timeout
        Seconds a step (or an undo) waits in all for other writers to release the write
        lock before failing with :class:`~mlncla.store.errors.KnowledgeBaseBusyError`
        (``0``: fail at once when another writer holds it). ``mlncla kb learn --wait``.
    snapshot_interval
        A step stores what it changed; every ``snapshot_interval``-th step stores the whole
        knowledge instead, which bounds the work to read a step (at most that many
        changes applied) at the price of one larger write in that many.
    quick_check_bytes
        Opening a file of at most this many bytes runs SQLite's ``PRAGMA quick_check`` on
        all of it (about 3 ms per MB: 0.15-0.2 s for 1,000 steps, 51 MB); a larger file
        has only its ``meta`` table quick-checked on opening, and the pages of the steps
        table are checked as they are read (SQLite checks every page it reads, the rows'
        checksums the rest). ``mlncla kb verify`` checks everything whatever the size.

    >>> StoreOptions(retries=-1)
    Traceback (most recent call last):
    ...
    mlncla.options.OptionError: StoreOptions.retries must be an integer >= 0, got -1
    """

    retries: int = 3
    timeout: float = 30.0
    snapshot_interval: int = 32
    quick_check_bytes: int = 16 << 20

    def __post_init__(self) -> None:
        validate(
            self,
            retries=Integer(low=0),
            timeout=Real(low=0),  # seconds
            snapshot_interval=Integer(low=1),
            quick_check_bytes=Integer(low=0),
        )


@dataclass(frozen=True, kw_only=True)
class StoreHooks:
    """Injection points for tests and instrumentation (no effect when left ``None``).

    on_connect
        Called with every new SQLite connection (e.g. to set a pragma).
    before_commit
        Called with the step number inside the write transaction, after the step's row
        is written and before it is committed.
    """

    on_connect: Callable[[sqlite3.Connection], None] | None = None
    before_commit: Callable[[int], None] | None = None


def _immutable_uri(path: Path) -> str | None:
    """An ``immutable`` URI for a knowledge base on a file system mounted read-only, with
    no ``-wal`` file beside it (else None: an ordinary connection).

    SQLite reads a WAL-mode file only through its ``-shm`` file, which it cannot create on
    a read-only mount; nothing can change the file there, so it is opened as immutable
    (no locks, no side files). A ``-wal`` file beside it may hold committed steps that an
    immutable connection would not see, so then the ordinary connection (and its error)
    is kept. (A read-only bind mount of a file system written through another mount
    would break the premise: do not share a KB that way.)
    """
    try:
        read_only = bool(os.statvfs(path.absolute().parent).f_flag & os.ST_RDONLY)
    except OSError:
        return None
    if not read_only or not path.is_file() or Path(f"{path}-wal").exists():
        return None
    return f"file:{urllib.parse.quote(str(path.absolute()))}?mode=ro&immutable=1"


class Connections:
    """The connections to one file, one per thread; closed together by :meth:`close`."""

    def __init__(self, path: Path, options: StoreOptions, hooks: StoreHooks) -> None:
        self.path = path
        self.options = options
        self.hooks = hooks
        self._local = threading.local()
        self._lock = threading.Lock()
        self._all: list[sqlite3.Connection] = []
        self._closed = False

    def get(self, what: str = "opening the knowledge base") -> sqlite3.Connection:
        """This thread's connection (opened on first use, ``what`` naming why)."""
        if self._closed:
            raise KnowledgeBaseError(
                f"{self.path} is closed", hint="open it again with KnowledgeBase.open"
            )
        connection: sqlite3.Connection | None = getattr(self._local, "connection", None)
        if connection is None:
            uri = _immutable_uri(self.path)
            with self.guard(what):
                connection = sqlite3.connect(
                    uri or self.path,
                    uri=uri is not None,
                    isolation_level=None,
                    timeout=self.options.timeout,
                    check_same_thread=False,  # only close() touches it from another thread
                )
                if self.hooks.on_connect is not None:
                    self.hooks.on_connect(connection)
            with self._lock:
                self._all.append(connection)
            self._local.connection = connection
        return connection

    def close(self) -> None:
        """Close every thread's connection; a later :meth:`get` raises
        :class:`KnowledgeBaseError`."""
        with self._lock:
            self._closed = True
            connections, self._all = self._all, []
        for connection in connections:
            connection.close()

    @contextmanager
    def guard(self, what: str) -> Iterator[None]:
        """Run a block of SQLite calls; their errors become typed knowledge-base errors."""
        try:
            yield
        except sqlite3.Error as error:
            raise storage_error(self.path, what, error) from error

    @contextmanager
    def write(self, what: str, wait: float | None = None) -> Iterator[sqlite3.Connection]:
        """A write transaction (``BEGIN IMMEDIATE``): committed at the end, rolled back on
        any exception, including a typed one raised for an SQLite failure. ``wait``: the
        seconds to wait for the write lock (default ``StoreOptions.timeout``)."""
        connection = self.get()
        wait = self.options.timeout if wait is None else max(wait, 0.0)
        try:
            with self.guard(what):
                # SQLite's busy handler retries the lock until this many milliseconds.
                connection.execute(f"PRAGMA busy_timeout = {round(wait * 1000)}")
                connection.execute("BEGIN IMMEDIATE")
        except KnowledgeBaseBusyError as error:
            raise KnowledgeBaseBusyError(
                f"{error.message}; waited {wait:g} s", hint=error.hint
            ) from error
        try:
            with self.guard(what):
                yield connection
                connection.execute("COMMIT")
        except BaseException:
            if connection.in_transaction:
                with self.guard(f"rolling back {what}"):
                    connection.execute("ROLLBACK")
            raise
