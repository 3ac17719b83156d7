"""Errors as JSON: every :class:`~mlncla.errors.MlnclaError` becomes a 4xx (or 5xx for a
storage failure) response whose body carries the same message, hint and position as the
CLI prints.
"""

from __future__ import annotations

from typing import Any

from mlncla.errors import MlnclaError
from mlncla.service.decode import RequestSchemaError
from mlncla.service.inputs import ServiceNotFoundError
from mlncla.store import (
    KnowledgeBaseBusyError,
    KnowledgeBaseDamagedError,
    KnowledgeBaseError,
    KnowledgeBaseFullError,
    KnowledgeBaseReadOnlyError,
    StepConflictError,
)

__all__ = [
    "AuthenticationError",
    "HostNotAllowedError",
    "TimeLimitError",
    "WorkerCrashedError",
    "error_body",
    "status_of",
]


class TimeLimitError(MlnclaError, TimeoutError):
    """A request ran out of time (HTTP 504); its worker was stopped, nothing was stored."""


class WorkerCrashedError(MlnclaError, RuntimeError):
    """A worker process ended while computing a request (HTTP 500: killed, out of memory)."""


class AuthenticationError(MlnclaError, PermissionError):
    """A request without the service's bearer token, or with another one (HTTP 401)."""


class HostNotAllowedError(MlnclaError, PermissionError):
    """A request whose ``Host`` is not one the service answers to (HTTP 400)."""


_STATUS: list[tuple[type[MlnclaError], int]] = [
    (StepConflictError, 409),
    (KnowledgeBaseDamagedError, 500),  # the stored file's fault: never an answer
    (KnowledgeBaseBusyError, 503),
    (KnowledgeBaseReadOnlyError, 503),
    (KnowledgeBaseFullError, 507),
    (ServiceNotFoundError, 404),
    (RequestSchemaError, 422),
    (TimeLimitError, 504),
    (WorkerCrashedError, 500),
    (AuthenticationError, 401),
]


def status_of(error: MlnclaError) -> int:
    """The HTTP status for an error: the client's fault (4xx) unless the disk's (5xx).

    >>> status_of(StepConflictError("overtaken")), status_of(MlnclaError("bad input"))
    (409, 400)
    """
    for kind, status in _STATUS:
        if isinstance(error, kind):
            return status
    if isinstance(error, KnowledgeBaseError) and error.message.startswith("no step"):
        return 404
    return 400


def error_body(error: MlnclaError) -> dict[str, Any]:
    """``{"error", "message", "hint", "file", "line", "column", "excerpt", "text"}``;
    ``text`` is exactly what the CLI prints after ``error: ``.

    >>> from mlncla.errors import SourceSpan
    >>> body = error_body(MlnclaError("bad", span=SourceSpan("a.db", 2, 3), hint="fix it"))
    >>> body["text"], body["file"], body["line"], body["column"]
    ('a.db:2:3: bad\\nhint: fix it', 'a.db', 2, 3)
    """
    span = error.span
    return {
        "error": type(error).__name__,
        "message": error.message,
        "hint": error.hint,
        "file": None if span is None else span.path,
        "line": None if span is None else span.line,
        "column": None if span is None else span.column,
        "excerpt": None if span is None else span.excerpt() or None,
        "text": str(error),
    }
