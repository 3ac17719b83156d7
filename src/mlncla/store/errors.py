"""What can go wrong with a knowledge base file, as typed errors that say where and what to do.

SQLite reports failures by result code (``SQLITE_READONLY``, ``SQLITE_FULL``,
``SQLITE_BUSY``, ...); :func:`storage_error` turns one into the matching
:class:`KnowledgeBaseError` subclass naming the file, what was being done, the true cause
(a read-only file, folder or file system; a full disk or a size limit; another writer) and
the fix. A failed write is always rolled back, so the file is left as it was.

A file whose content no longer is what was written (a checksum that does not match, a row
that does not decode, SQLite's own check failing) raises :class:`KnowledgeBaseDamagedError`,
never an answer computed from what is left.
"""

from __future__ import annotations

import os
import shutil
import sqlite3
from pathlib import Path

from mlncla.errors import MlnclaError

__all__ = [
    "KnowledgeBaseBusyError",
    "KnowledgeBaseDamagedError",
    "KnowledgeBaseError",
    "KnowledgeBaseFullError",
    "KnowledgeBaseReadOnlyError",
    "StepConflictError",
    "damaged",
    "read_only_cause",
    "storage_error",
    "truncation_note",
]

# Below this many free bytes, SQLITE_FULL is the disk's; above, a size limit's.
_NEARLY_FULL = 4 << 20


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


class KnowledgeBaseDamagedError(KnowledgeBaseError):
    """The file is damaged: a step's checksum does not match, a row does not decode, or
    SQLite's integrity check fails. Nothing is read from a damaged file."""


def damaged(path: Path, where: str, problem: str) -> KnowledgeBaseDamagedError:
    """The error for damage found in ``where`` (e.g. ``"step 3"``) of the file at ``path``.

    >>> print(damaged(Path("robot.kb"), "step 3", "checksum mismatch"))
    robot.kb is damaged: step 3: checksum mismatch
    hint: restore robot.kb from a backup; 'mlncla kb verify robot.kb' lists every damaged step
    """
    return KnowledgeBaseDamagedError(
        f"{path} is damaged: {where}: {problem}",
        hint=f"restore {path} from a backup; 'mlncla kb verify {path}' lists every damaged step",
    )


def truncation_note(path: Path) -> str:
    """``"; the file is N bytes, its header says M"`` if the file is shorter than its
    SQLite header says (it was cut short), else ``""``."""
    try:
        with path.open("rb") as file:
            header = file.read(100)
        size = path.stat().st_size
    except OSError:
        return ""
    if len(header) < 100 or not header.startswith(b"SQLite format 3\0"):
        return ""
    page_size = int.from_bytes(header[16:18], "big")
    page_size = 65536 if page_size == 1 else page_size
    pages = int.from_bytes(header[28:32], "big")
    # The header's page count is valid only if written by the same change as its counter.
    if header[24:28] != header[92:96] or size >= pages * page_size:
        return ""
    return f"; the file is {size:,} bytes, its header says {pages * page_size:,} (it was cut short)"


def _nearest_existing(path: Path) -> Path:
    path = path.absolute()
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _read_only_reason(path: Path, folder_first: bool = False) -> tuple[str, str] | None:
    """``(cause, fix)`` if the operating system says ``path`` cannot be written, else None.
    ``folder_first``: SQLite failed to create a side file, so a read-only folder is the
    cause even if the file is read-only too."""
    folder = path.absolute().parent
    try:
        mounted_read_only = bool(os.statvfs(_nearest_existing(folder)).f_flag & os.ST_RDONLY)
    except OSError:
        mounted_read_only = False
    copy = "or copy it to a writable disk"
    if mounted_read_only:
        return (
            f"the file system holding {folder} is mounted read-only",
            f"remount it read-write, {copy}",
        )
    file = None
    if path.exists() and not os.access(path, os.W_OK):
        file = (f"the file {path} is read-only", f"make it writable (chmod u+w {path}), {copy}")
    if file is not None and not folder_first:
        return file
    if folder.exists() and not os.access(folder, os.W_OK):
        return (
            f"its folder {folder} is read-only (SQLite creates {path.name}-wal and "
            f"{path.name}-shm beside the file, to read it as well as to write it)",
            f"make the folder writable, {copy}",
        )
    return file


def read_only_cause(path: Path, folder_first: bool = False) -> tuple[str, str]:
    """``(cause, fix)`` for a knowledge base at ``path`` that cannot be written.

    SQLite says only "read-only"; the operating system says whether it is the file system,
    the folder (SQLite creates ``KB-wal`` and ``KB-shm`` beside the file, also to read it)
    or the file itself. ``os.access`` honours a read-only mount even for root.
    """
    return _read_only_reason(path, folder_first) or (
        "the knowledge base is read-only",
        f"make {path} and its folder writable (SQLite also writes {path.name}-wal and "
        f"{path.name}-shm beside it), or copy it to a writable disk",
    )


def _full_cause(path: Path) -> tuple[str, str]:
    try:
        free = shutil.disk_usage(_nearest_existing(path.absolute().parent)).free
    except OSError:
        free = 0
    if free < _NEARLY_FULL:
        return (
            f"the disk is full ({free:,} bytes free)",
            f"free some space on the disk holding {path} (nothing was written), then retry",
        )
    return (
        f"the database reached its size limit (SQLite's max_page_count), with {free:,} "
        "bytes free on the disk",
        "raise the limit set on the connection (PRAGMA max_page_count); nothing was written",
    )


def storage_error(path: Path, what: str, error: sqlite3.Error) -> KnowledgeBaseError:
    """The typed error for an SQLite failure while doing ``what`` on the file at ``path``.

    >>> import sqlite3
    >>> from pathlib import Path
    >>> cause = sqlite3.OperationalError("database is locked")
    >>> print(storage_error(Path("robot.kb"), "writing step 3", cause))  # doctest: +ELLIPSIS
    robot.kb: cannot finish writing step 3: another process or thread holds ... (database is locked)
    hint: retry when the other step has finished, or wait longer ...; nothing was written
    """
    name = getattr(error, "sqlite_errorname", None) or ""
    detail = str(error)
    lowered = detail.lower()
    if name.startswith("SQLITE_READONLY") or "readonly" in lowered or "read-only" in lowered:
        cause, fix = read_only_cause(path, folder_first=name == "SQLITE_READONLY_DIRECTORY")
        return KnowledgeBaseReadOnlyError(
            f"{path}: cannot finish {what}: {cause} ({detail})", hint=f"{fix}; nothing was written"
        )
    if name.startswith("SQLITE_FULL") or "disk is full" in lowered:
        cause, fix = _full_cause(path)
        return KnowledgeBaseFullError(f"{path}: cannot finish {what}: {cause} ({detail})", hint=fix)
    if name.startswith(("SQLITE_BUSY", "SQLITE_LOCKED")) or "locked" in lowered:
        return KnowledgeBaseBusyError(
            f"{path}: cannot finish {what}: another process or thread holds the knowledge base's "
            f"write lock ({detail})",
            hint="retry when the other step has finished, or wait longer ('mlncla kb learn "
            "--wait SECONDS', StoreOptions(timeout=...)); nothing was written",
        )
    if name.startswith("SQLITE_CANTOPEN") or "unable to open" in lowered:
        # SQLite could not open the file, or create it or its side files (-wal, -shm).
        reason = _read_only_reason(path, folder_first=True)
        if reason is not None:
            return KnowledgeBaseReadOnlyError(
                f"{path}: cannot finish {what}: {reason[0]} ({detail})", hint=reason[1]
            )
        if not path.absolute().parent.is_dir():
            return KnowledgeBaseError(
                f"{path}: cannot finish {what}: the folder {path.absolute().parent} does not "
                f"exist ({detail})",
                hint="create the folder first, or check the path",
            )
        return KnowledgeBaseError(
            f"{path}: cannot finish {what}: the file cannot be opened or read ({detail})",
            hint=f"check that {path} exists, is on a mounted disk and is readable",
        )
    if name.startswith("SQLITE_IOERR") or "disk i/o error" in lowered:  # (3.10: no name)
        cause, fix = _full_cause(path)
        if cause.startswith("the disk is full"):
            # e.g. the -shm file could not be grown: SQLite says "disk I/O error"
            return KnowledgeBaseFullError(
                f"{path}: cannot finish {what}: {cause} ({detail})", hint=fix
            )
        return KnowledgeBaseError(
            f"{path}: cannot finish {what}: the disk failed to read or write ({detail})",
            hint=f"check the disk holding {path} (nothing was written), then retry",
        )
    if name.startswith("SQLITE_NOTADB") or "not a database" in lowered:
        return KnowledgeBaseError(
            f"{path} is not an mlncla knowledge base ({detail})",
            hint="check the path; knowledge bases are made by 'mlncla kb init'",
        )
    if name.startswith("SQLITE_CORRUPT") or "malformed" in lowered:
        return damaged(
            path,
            f"the SQLite file (while {what})",
            f"SQLite reports: {detail}{truncation_note(path)}",
        )
    return KnowledgeBaseError(
        f"{path}: cannot finish {what}: SQLite failed ({detail})",
        hint="nothing was written; if this persists, export the knowledge and re-create the KB",
    )
