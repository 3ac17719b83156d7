"""The typed storage errors name the true cause: a read-only file, folder or file system, a
full disk or a size limit, another writer's lock.

Two kinds of test. Simulated (at the OS boundary): ``storage_error`` is given the SQLite
error a failure raises, with ``os.statvfs``, ``os.access`` or ``shutil.disk_usage``
monkeypatched to say what the operating system would. Real: the commands run in a child
process, on a tmpfs mounted read-only or filled up in a private mount namespace
(``unshare -m``, needs root; the mount vanishes with the process), or as an unprivileged
user (``setpriv``, as root; the machine's tests run as root, for whom permission bits do
not stop writes). The real tests are skipped where the tool or the privilege is missing.
"""

from __future__ import annotations

import json
import os
import shutil
import sqlite3
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

from mlncla.store import (
    KnowledgeBase,
    KnowledgeBaseBusyError,
    KnowledgeBaseDamagedError,
    KnowledgeBaseError,
    KnowledgeBaseFullError,
    KnowledgeBaseReadOnlyError,
)
from mlncla.store.errors import storage_error
from mlncla.syntax import load_mln
from tests.store.steps import CONFIG

_STEP = "IsA(Cat, Animal)\nHasVisualAttribute(Cat, Furry)\nHasAffordance(Cat, Feed)\n"


def _error(message: str, name: str) -> sqlite3.OperationalError:
    error = sqlite3.OperationalError(message)
    error.sqlite_errorname = name  # as SQLite sets it
    return error


@pytest.fixture
def kb(tmp_path: Path) -> Path:
    path = tmp_path / "robot.kb"
    path.write_bytes(b"")  # storage_error only looks at the file's existence
    return path


def _statvfs(read_only: bool) -> Any:
    flag = os.ST_RDONLY if read_only else 0
    return lambda path: SimpleNamespace(f_flag=flag)


def test_a_read_only_file_system_is_named(kb: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(os, "statvfs", _statvfs(True))
    for name, message in [
        ("SQLITE_READONLY", "attempt to write a readonly database"),
        ("SQLITE_CANTOPEN", "unable to open database file"),
    ]:
        error = storage_error(kb, "writing a learn step", _error(message, name))
        assert isinstance(error, KnowledgeBaseReadOnlyError) and isinstance(error, PermissionError)
        assert error.message == (
            f"{kb}: cannot finish writing a learn step: the file system holding {kb.parent} "
            f"is mounted read-only ({message})"
        )
        assert error.hint is not None and error.hint.startswith("remount it read-write, or copy")


def test_a_read_only_file_and_a_read_only_folder_are_told_apart(
    kb: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(os, "statvfs", _statvfs(False))
    read_only = {kb}
    monkeypatch.setattr(os, "access", lambda path, mode: Path(path) not in read_only)
    write = _error("attempt to write a readonly database", "SQLITE_READONLY")
    error = storage_error(kb, "writing a learn step", write)
    assert f"the file {kb} is read-only (attempt" in error.message
    assert error.hint is not None and error.hint.startswith(f"make it writable (chmod u+w {kb})")

    read_only = {kb, kb.parent}
    # SQLite could not create robot.kb-shm: the folder is the cause, whatever the file.
    for cause in [
        _error("attempt to write a readonly database", "SQLITE_READONLY_DIRECTORY"),
        _error("unable to open database file", "SQLITE_CANTOPEN"),
    ]:
        error = storage_error(kb, "opening the knowledge base", cause)
        assert isinstance(error, KnowledgeBaseReadOnlyError)
        assert f"its folder {kb.parent} is read-only (SQLite creates robot.kb-wal and " in (
            error.message
        )
        assert "not an mlncla knowledge base" not in error.message

    read_only = set()  # SQLite says read-only, the OS does not say why (PRAGMA query_only)
    error = storage_error(kb, "writing a learn step", write)
    assert "the knowledge base is read-only (attempt" in error.message


def test_a_full_disk_and_a_size_limit_are_told_apart(
    kb: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    full = _error("database or disk is full", "SQLITE_FULL")
    monkeypatch.setattr(shutil, "disk_usage", lambda path: SimpleNamespace(free=12_288))
    error = storage_error(kb, "writing a learn step", full)
    assert isinstance(error, KnowledgeBaseFullError)
    assert "the disk is full (12,288 bytes free) (database or disk is full)" in error.message
    monkeypatch.setattr(shutil, "disk_usage", lambda path: SimpleNamespace(free=50 << 30))
    error = storage_error(kb, "writing a learn step", full)
    assert "reached its size limit (SQLite's max_page_count), with 53,687,091,200 bytes" in (
        error.message
    )


def test_locks_damage_foreign_files_and_missing_folders(tmp_path: Path) -> None:
    kb = tmp_path / "robot.kb"
    error = storage_error(kb, "writing a learn step", _error("database is locked", "SQLITE_BUSY"))
    assert isinstance(error, KnowledgeBaseBusyError) and isinstance(error, TimeoutError)
    corrupt = _error("database disk image is malformed", "SQLITE_CORRUPT")
    error = storage_error(kb, "reading the knowledge", corrupt)
    assert isinstance(error, KnowledgeBaseDamagedError)
    assert error.message == (
        f"{kb} is damaged: the SQLite file (while reading the knowledge): SQLite reports: "
        "database disk image is malformed"
    )
    error = storage_error(kb, "opening", _error("file is not a database", "SQLITE_NOTADB"))
    assert error.message == f"{kb} is not an mlncla knowledge base (file is not a database)"
    assert not isinstance(error, KnowledgeBaseDamagedError)
    missing = tmp_path / "no" / "such" / "robot.kb"
    error = storage_error(missing, "creating", _error("unable to open", "SQLITE_CANTOPEN"))
    assert f"the folder {missing.parent} does not exist" in error.message


# -- real failures, in a child process ----------------------------------------------------

# Runs each command line of argv[1] (JSON) through the CLI; prints their results as JSON.
_RUN = """
import contextlib, io, json, sys
from mlncla.cli import main
results = []
for argv in json.loads(sys.argv[1]):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(argv)
        except BaseException as error:  # a traceback would reach the user: report it
            status = f"raised {type(error).__name__}: {error}"
    results.append([status, out.getvalue(), err.getvalue()])
print(json.dumps(results))
"""


def _results(command: list[str], commands: list[list[str]], env: dict[str, str]) -> list[Any]:
    run = subprocess.run(
        [*command, json.dumps(commands)],
        capture_output=True,
        text=True,
        env={**os.environ, **env},
        timeout=120,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    return list(json.loads(run.stdout.splitlines()[-1]))


def _can(*command: str) -> bool:
    if os.geteuid() != 0 or shutil.which(command[0]) is None:
        return False
    return subprocess.run([*command, "true"], capture_output=True).returncode == 0


@pytest.fixture
def world(zhu2014: Path) -> Iterator[Path]:
    """A folder any user may enter, with a knowledge base and a step to learn."""
    folder = Path(tempfile.mkdtemp(prefix="mlncla-storage-"))
    try:
        folder.chmod(0o755)
        KnowledgeBase.create(
            folder / "robot.kb", load_mln(zhu2014 / "affordance.mln"), CONFIG
        ).close()
        (folder / "step.db").write_text(_STEP)
        cache = folder / "cache"
        cache.mkdir(mode=0o777)
        cache.chmod(0o777)
        yield folder
    finally:
        for path in folder.rglob("*"):
            if path.is_dir():
                path.chmod(0o755)
        shutil.rmtree(folder)


def _env(world: Path) -> dict[str, str]:
    return {"XDG_CACHE_HOME": str(world / "cache"), "NUMBA_CACHE_DIR": str(world / "cache")}


@pytest.mark.skipif(not _can("unshare", "-m"), reason="needs root and unshare -m")
def test_a_read_only_file_system_and_a_full_disk_for_real(world: Path, zhu2014: Path) -> None:
    ro, full = world / "ro", world / "full"
    ro.mkdir()
    full.mkdir()
    script = world / "run.py"
    script.write_text(_RUN)
    kb = str(world / "robot.kb")
    shell = (
        f"mount -t tmpfs tmpfs {ro} && cp {kb} {ro}/ && mount -o remount,ro {ro} && "
        f"mount -t tmpfs -o size=1m tmpfs {full} && cp {kb} {full}/ && "
        f"(cat /dev/zero > {full}/filler 2>/dev/null; true) && "
        f'exec {sys.executable} {script} "$0"'
    )
    step = str(world / "step.db")
    mln = str(zhu2014 / "affordance.mln")
    results = _results(
        ["unshare", "-m", "sh", "-c", shell],
        [
            ["kb", "init", f"{ro}/new.kb", "--mln", mln],
            ["kb", "show", f"{ro}/robot.kb"],
            ["kb", "learn", f"{ro}/robot.kb", "--db", step],
            ["kb", "learn", f"{full}/robot.kb", "--db", step],
        ],
        _env(world),
    )
    (init, show, learn, filled) = results
    # init: a traceback (OSError from unlink) before the read-only mount was named
    assert init[0] == 1, init
    assert init[2].startswith(
        f"error: {ro}/new.kb: cannot finish creating the knowledge base: the file system "
        f"holding {ro} is mounted read-only (unable to open database file)\n"
    ), init[2]
    assert show[0] == 0 and show[1].startswith(f"knowledge base {ro}/robot.kb at step 0\n")
    assert learn[0] == 1
    assert "cannot finish writing a learn step: the file system holding" in learn[2]
    assert filled[0] == 1, filled
    # (SQLite cannot even grow robot.kb-shm there: "disk I/O error"; writing a step to a
    # disk that fills up later is SQLITE_FULL, as the page-limit test shows.)
    assert filled[2].startswith(
        f"error: {full}/robot.kb: cannot finish opening the knowledge base: the disk is full ("
    ), filled[2]
    assert not (ro / "robot.kb").exists()  # the mounts were private to the child


# (the unprivileged user must be able to run this interpreter: one installed under root's
# home, such as pyenv's, is not readable by it)
@pytest.mark.skipif(
    not _can(
        "setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", sys.executable, "-c", "pass"
    ),
    reason="needs root, setpriv, and an interpreter the unprivileged user can run",
)
def test_a_read_only_folder_and_file_for_an_unprivileged_user(world: Path) -> None:
    locked, open_folder = world / "locked", world / "open"
    for folder in (locked, open_folder):
        folder.mkdir()
        shutil.copy(world / "robot.kb", folder / "robot.kb")
        (folder / "robot.kb").chmod(0o444)
    locked.chmod(0o555)
    open_folder.chmod(0o777)
    script = world / "run.py"
    script.write_text(_RUN)
    nobody = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"]
    show, learn = _results(
        [*nobody, sys.executable, str(script)],
        [
            ["kb", "show", str(locked / "robot.kb")],
            ["kb", "learn", str(open_folder / "robot.kb"), "--db", str(world / "step.db")],
        ],
        _env(world),
    )
    # The read-only KB in a read-only folder was "not an mlncla knowledge base".
    assert show[0] == 1, show
    assert show[2].startswith(
        f"error: {locked}/robot.kb: cannot finish opening the knowledge base: its folder "
        f"{locked} is read-only (SQLite creates robot.kb-wal and robot.kb-shm beside the file"
    ), show[2]
    assert learn[0] == 1, learn
    assert (
        f"cannot finish writing a learn step: the file {open_folder}/robot.kb is read-only"
        in learn[2]
    ), learn[2]


def test_a_knowledge_base_that_cannot_be_created_leaves_no_file(tmp_path: Path) -> None:
    missing = tmp_path / "no" / "robot.kb"
    with pytest.raises(KnowledgeBaseError, match="does not exist"):
        KnowledgeBase.create(
            missing, load_mln(Path(__file__).parents[1] / "golden/conformance/coin/model.mln")
        )
    assert not missing.parent.exists()
