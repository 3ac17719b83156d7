"""What can go wrong with a knowledge base file, as typed errors that say where and what to do.

SQLite reports failures by result code (``SQLITE_READONLY``, ``SQLITE_FULL``,
``SQLITE_BUSY``, ...); :func:`storage_error` turns one into the matching
:class:`KnowledgeBaseError` subclass naming the file, what was being done and the fix.
A failed write is always rolled back, so the file is left as it was.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

from mlncla.errors import MlnclaError

__all__ = [
    "KnowledgeBaseBusyError",
    "KnowledgeBaseError",
    "KnowledgeBaseFullError",
    "KnowledgeBaseReadOnlyError",
    "StepConflictError",
    "storage_error",
]


class KnowledgeBaseError(MlnclaError, OSError):
    """The knowledge base file is missing, not a knowledge base, or of another version."""


class StepConflictError(KnowledgeBaseError):
    """A step was computed on a base step that is no longer the knowledge base's last one."""


class KnowledgeBaseBusyError(KnowledgeBaseError, TimeoutError):
    """Another connection held the write lock for longer than the timeout."""


class KnowledgeBaseReadOnlyError(KnowledgeBaseError, PermissionError):
    """The file (or its folder, or the file system) cannot be written."""


class KnowledgeBaseFullError(KnowledgeBaseError):
    """The disk (or a size limit on the database) is full."""


def storage_error(path: Path, what: str, error: sqlite3.Error) -> KnowledgeBaseError:
    """The typed error for an SQLite failure while doing ``what`` on the file at ``path``.

    >>> import sqlite3
    >>> from pathlib import Path
    >>> cause = sqlite3.OperationalError("database or disk is full")
    >>> print(storage_error(Path("robot.kb"), "writing step 3", cause))
    robot.kb: cannot finish writing step 3: the disk is full (database or disk is full)
    hint: free some space on the disk holding robot.kb (nothing was written), then retry
    """
    name = getattr(error, "sqlite_errorname", None) or ""
    detail = str(error)
    lowered = detail.lower()
    if name.startswith("SQLITE_READONLY") or "readonly" in lowered or "read-only" in lowered:
        return KnowledgeBaseReadOnlyError(
            f"{path}: cannot finish {what}: the knowledge base is read-only ({detail})",
            hint=f"make {path} and its folder writable (SQLite also writes {path.name}-wal and "
            f"{path.name}-shm beside it), or copy it to a writable disk; nothing was written",
        )
    if name.startswith("SQLITE_FULL") or "disk is full" in lowered:
        return KnowledgeBaseFullError(
            f"{path}: cannot finish {what}: the disk is full ({detail})",
            hint=f"free some space on the disk holding {path} (nothing was written), then retry",
        )
    if name.startswith(("SQLITE_BUSY", "SQLITE_LOCKED")) or "locked" in lowered:
        return KnowledgeBaseBusyError(
            f"{path}: cannot finish {what}: another process or thread holds the knowledge base's "
            f"write lock ({detail})",
            hint="retry when the other step has finished, or give a longer lock timeout "
            "(StoreOptions(timeout=...)); nothing was written",
        )
    if name.startswith(("SQLITE_CANTOPEN", "SQLITE_IOERR")) or "unable to open" in lowered:
        return KnowledgeBaseError(
            f"{path}: cannot finish {what}: the file cannot be opened or read ({detail})",
            hint=f"check that {path} exists, is on a mounted disk and is readable",
        )
    if name.startswith(("SQLITE_CORRUPT", "SQLITE_NOTADB")) or "not a database" in lowered:
        return KnowledgeBaseError(
            f"{path} is not an mlncla knowledge base, or it is damaged ({detail})",
            hint="check the path; knowledge bases are made by 'mlncla kb init'",
        )
    return KnowledgeBaseError(
        f"{path}: cannot finish {what}: SQLite failed ({detail})",
        hint="nothing was written; if this persists, export the knowledge and re-create the KB",
    )
