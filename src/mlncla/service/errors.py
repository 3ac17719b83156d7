"""Errors as JSON: every :class:`~mlncla.errors.MlnclaError` becomes a 4xx (or 5xx for a
storage failure) response whose body carries the same message, hint and position as the
CLI prints.
"""

from __future__ import annotations

from typing import Any

from mlncla.errors import MlnclaError
from mlncla.service.inputs import ServiceNotFoundError
from mlncla.store import (
    KnowledgeBaseBusyError,
    KnowledgeBaseError,
    KnowledgeBaseFullError,
    KnowledgeBaseReadOnlyError,
    StepConflictError,
)

__all__ = ["error_body", "status_of"]


def status_of(error: MlnclaError) -> int:
    """The HTTP status for an error: the client's fault (4xx) unless the disk's (5xx).

    >>> status_of(StepConflictError("overtaken")), status_of(MlnclaError("bad input"))
    (409, 400)
    """
    if isinstance(error, StepConflictError):
        return 409
    if isinstance(error, KnowledgeBaseBusyError | KnowledgeBaseReadOnlyError):
        return 503
    if isinstance(error, KnowledgeBaseFullError):
        return 507
    if isinstance(error, KnowledgeBaseError) and error.message.startswith("no step"):
        return 404
    if isinstance(error, ServiceNotFoundError):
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
