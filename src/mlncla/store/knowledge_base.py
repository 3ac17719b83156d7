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
import json
import logging
import threading
import time
from collections.abc import Mapping
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

from mlncla.errors import MlnclaError
from mlncla.knowledge.config import LearnerConfig
from mlncla.knowledge.cumulative import CumulativeLearner, StepEvidence, step_inputs
from mlncla.knowledge.knowledge_list import KnowledgeList
from mlncla.knowledge.learner import learning_step
from mlncla.knowledge.report import StepReport
from mlncla.model.mln import MLN
from mlncla.options import OptionError
from mlncla.store.connections import Connections, StoreHooks, StoreOptions
from mlncla.store.errors import KnowledgeBaseError, damaged
from mlncla.store.history import HistoryEntry, digest
from mlncla.store.reading import StepReading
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
from mlncla.store.writing import StepWriting, last_step, now
from mlncla.syntax import parse_mln

__all__ = ["SCHEMA_VERSION", "HistoryEntry", "KnowledgeBase", "digest"]

log = logging.getLogger(__name__)

_CACHED_STEPS = 4


class KnowledgeBase(StepReading, StepWriting):
    """A knowledge base on disk. Create with :meth:`create`, open with :meth:`open`.

    The same ``learn`` / ``query`` / ``explain`` as :class:`CumulativeLearner`, each step
    stored as one transaction, plus :meth:`history`, :meth:`undo` and :meth:`export`.
    See ``docs/python-api.md`` for a worked example.

    >>> import tempfile
    >>> from mlncla.syntax import parse_database, parse_mln
    >>> mln = parse_mln("Shape(object, shape)\\nAff(object, action)\\nShape(o, +s) => Aff(o, +a)")
    >>> folder = tempfile.mkdtemp()
    >>> with KnowledgeBase.create(f"{folder}/robot.kb", mln, LearnerConfig(query=("Aff",))) as kb:
    ...     report = kb.learn(evidence=["Shape(Ball, Round)", "Aff(Ball, Throw)"])
    ...     report.step, report.base, [e.kind for e in kb.history()]
    (1, 0, ['init', 'learn'])
    >>> with KnowledgeBase.open(f"{folder}/robot.kb") as kb:
    ...     round(kb.query(["Shape(Cup, Round)"]).probability("Aff(Cup, Throw)"), 3)
    0.739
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
        self._learners: dict[int, CumulativeLearner] = {}
        self._config: LearnerConfig | None = None

    # -- lifecycle ---------------------------------------------------------------------
    @classmethod
    def create(
        cls,
        path: str | Path,
        mln: MLN | str,
        config: LearnerConfig | None = None,
        *,
        options: StoreOptions | None = None,
        hooks: StoreHooks | None = None,
    ) -> KnowledgeBase:
        """A new knowledge base holding ``mln`` as step 0.

        Parameters
        ----------
        path
            The file to create (it must not exist).
        mln
            The initial declarations and formulas: an MLN, or ``.mln`` text.
        config
            How its steps learn (stored with it; default ``LearnerConfig()``).
        options, hooks
            How the file is accessed (:class:`StoreOptions`; hooks are for tests).

        Raises
        ------
        KnowledgeBaseError
            If ``path`` exists, or cannot be written (a typed subclass says why).
        OptionError
            ``config`` is not a :class:`LearnerConfig`.
        MlnSyntaxError, SemanticError
            ``mln`` is text that does not parse.
        """
        path = Path(path)
        if path.exists():
            raise KnowledgeBaseError(
                f"{path} already exists", hint="choose another path, or delete the old file"
            )
        config = config or LearnerConfig()
        if not isinstance(config, LearnerConfig):
            raise OptionError(
                f"config must be a LearnerConfig, got {type(config).__name__}",
                hint="pass LearnerConfig(query=(...), strategy=...)",
            )
        if isinstance(mln, str):
            mln = parse_mln(mln, path="<mln>")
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
                        ("created", now()),
                        ("config", json.dumps(asdict(config))),
                    ],
                )
                write_meta_checksum(connection)
                values = (
                    0,
                    now(),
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
        """Close this thread's and the other threads' connections (``with`` does it)."""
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
            return last_step(self._connections.get())

    def knowledge(self, step: int | None = None) -> KnowledgeList:
        """The Knowledge List after ``step`` (default: the last step)."""
        return self.snapshot(step)[1]

    def snapshot(self, step: int | None = None) -> tuple[int, KnowledgeList]:
        """``(number, knowledge)`` of one step (default: the last), read consistently:
        a step's knowledge never changes once it is committed."""
        with self._connections.guard("reading the knowledge"):
            connection = self._connections.get()
            number = last_step(connection) if step is None else step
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
                        f"no step {number} in {self.path} (last: {last_step(connection)})"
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
        evidence: StepEvidence | None = None,
        *,
        formulas: str | None = None,
        inputs: Mapping[str, str] | None = None,
        base: int | None = None,
    ) -> StepReport:
        """One learning step, stored atomically: the arguments and the report of
        :meth:`CumulativeLearner.learn <mlncla.knowledge.CumulativeLearner.learn>`, with
        the report's ``step`` (the number it was stored as), ``base`` (the step it was
        computed on) and ``inputs`` filled in.

        Parameters
        ----------
        mln
            New declarations and formulas, as an MLN.
        evidence
            A :class:`Database`, a sequence of them, or ground literals as strings.
        formulas
            New rules as ``.mln`` text, parsed against the knowledge base's declarations
            (a rule over known predicates needs no declaration).
        inputs
            Input names (file names) -> their text, hashed into the history (``formulas``
            is hashed as ``<formulas>`` unless named here).
        base
            Pin the base step: if it is not the last step when the step is written,
            :class:`StepConflictError` is raised instead of recomputing.

        Returns
        -------
        StepReport

        Raises
        ------
        OptionError
            A bare string as evidence, or both ``mln`` and ``formulas``.
        MlnclaError
            Bad input (nothing is written).
        StepConflictError
            The base step was overtaken and may not be recomputed.
        KnowledgeBaseError
            The file cannot be written (a typed subclass says why; nothing is written).
        """
        config = self.config
        mln, databases = step_inputs(self.knowledge().signature, mln, evidence, formulas)
        named = dict(inputs or {})
        if formulas is not None and not named:
            named["<formulas>"] = formulas
        hashes = {name: digest(text) for name, text in named.items()}
        made: list[StepReport] = []

        def compute(knowledge: KnowledgeList) -> tuple[dict[str, Any], KnowledgeList]:
            started = time.perf_counter()
            new, report = learning_step(knowledge, config, mln, databases)
            report = replace(report, wall_time=time.perf_counter() - started, inputs=hashes)
            made.append(report)
            data = report.to_json()
            del data["step"], data["base"]  # not known until the step is written
            return data, new

        number, stored_base, _ = self._append("learn", hashes, compute, base)
        return replace(made[-1], step=number, base=stored_base)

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
