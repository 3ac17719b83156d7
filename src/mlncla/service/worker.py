"""A worker process: opens the knowledge base itself and computes one task at a time
(decode a large body, answer a query, learn a step), sent by :mod:`mlncla.service.pool`.

A task's reply is ``("ok", value)``, ``("error", status, body)`` for an
:class:`~mlncla.errors.MlnclaError` (the JSON error body, since exceptions do not always
survive pickling) or ``("internal", message, traceback)`` for a bug. The parent stops a
worker by closing its end of the pipe, or kills it when a task runs out of time: a step
is one SQLite transaction, so a killed step stores nothing.
"""

from __future__ import annotations

import gc
import logging
import signal
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from mlncla.errors import MlnclaError
from mlncla.grounding import GroundingOptions
from mlncla.knowledge import CumulativeLearner
from mlncla.service.compute import compute_query
from mlncla.service.decode import decode_body
from mlncla.service.errors import error_body, status_of
from mlncla.service.inputs import evidence_text, parse_evidence, parse_formulas
from mlncla.service.schemas import LearnRequest, QueryRequest
from mlncla.store import KnowledgeBase, StoreOptions

__all__ = ["DecodeTask", "LearnTask", "QueryTask", "ReadTask", "Reply", "Task", "run", "run_task"]

log = logging.getLogger(__name__)

Reply = tuple[Any, ...]


@dataclass(frozen=True)
class DecodeTask:
    """Parse and validate a large request body (off the server's event loop)."""

    model: type[BaseModel]
    body: bytes


@dataclass(frozen=True)
class QueryTask:
    """A query to answer from step ``step`` of the knowledge base, within the grounding budget
    ``grounding``."""

    step: int
    request: QueryRequest
    grounding: GroundingOptions


@dataclass(frozen=True)
class LearnTask:
    """A learning step to compute and store."""

    request: LearnRequest


@dataclass(frozen=True)
class ReadTask:
    """A read of the knowledge base too long for the event loop (the dashboard's pages):
    ``function(kb, *arguments)``, a module-level function (pickled by name)."""

    function: Callable[..., Any]
    arguments: tuple[Any, ...] = ()


Task = DecodeTask | QueryTask | LearnTask | ReadTask


class _State:
    def __init__(self, kb: KnowledgeBase) -> None:
        self.kb = kb

    def learner(self, step: int) -> CumulativeLearner:
        # The knowledge base keeps the last steps' learners (and their query models).
        return self.kb.learner(step)


def run_task(state: _State, task: Task) -> Reply:
    """One task's reply (never raises but for ``BaseException``)."""
    try:
        match task:
            case DecodeTask(model, body):
                return ("ok", decode_body(model, body))
            case QueryTask(step, request, grounding):
                return ("ok", compute_query(state.learner(step), step, request, grounding))
            case LearnTask(request):
                return ("ok", _learn(state.kb, request))
            case ReadTask(function, arguments):
                return ("ok", function(state.kb, *arguments))
        raise TypeError(f"unknown task {task!r}")
    except MlnclaError as error:
        return ("error", status_of(error), error_body(error))
    except Exception as error:
        return ("internal", f"{type(error).__name__}: {error}", traceback.format_exc())


def _learn(kb: KnowledgeBase, request: LearnRequest) -> dict[str, Any]:
    signature = kb.knowledge().signature
    inputs: dict[str, str] = {}
    mln = None
    if request.formulas is not None:
        mln = parse_formulas(request.formulas, request.formulas_name, signature)
        inputs[request.formulas_name] = request.formulas
    databases = []
    if request.evidence is not None:
        databases.append(parse_evidence(request.evidence, request.evidence_name))
        inputs[request.evidence_name] = evidence_text(request.evidence, request.evidence_name)
    return kb.learn(mln, databases, inputs=inputs, base=request.base).to_json()


def run(connection: Connection, path: Path, options: StoreOptions) -> None:
    """A worker's life: open the knowledge base, say ``("ready", pid)``, then answer
    tasks until the parent closes the pipe."""
    # Ctrl-C reaches every process of the terminal's group; the parent stops workers.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        kb = KnowledgeBase.open(path, options=options)
    except MlnclaError as error:
        connection.send(("error", status_of(error), error_body(error)))
        return
    # What the imports and the open store made lives as long as the worker: the cyclic
    # collector's full runs leave it alone instead of scanning it all (about 0.1 s each,
    # in the middle of a step: benchmarks/bench_step_latency.py). The knowledge read
    # below is not frozen: a later step replaces it and it must be collected.
    gc.collect()
    gc.freeze()
    try:
        state = _State(kb)
        try:
            state.learner(kb.step)  # the first query does not pay for reading the knowledge
        except MlnclaError as error:
            connection.send(("error", status_of(error), error_body(error)))
            return
        connection.send(("ready", None))
        while True:
            try:
                task = connection.recv()
            except (EOFError, OSError):  # the parent is gone or closed the pipe
                return
            connection.send(run_task(state, task))
    finally:
        kb.close()
