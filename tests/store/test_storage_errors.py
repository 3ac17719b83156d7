"""SQLite failures become typed, positioned errors and leave the file byte-identical."""

from __future__ import annotations

import re
import sqlite3
from collections.abc import Callable
from pathlib import Path

import pytest

from mlncla.errors import MlnclaError
from mlncla.options import OptionError
from mlncla.store import (
    KnowledgeBase,
    KnowledgeBaseBusyError,
    KnowledgeBaseError,
    KnowledgeBaseFullError,
    KnowledgeBaseReadOnlyError,
    StoreHooks,
    StoreOptions,
)
from mlncla.syntax import load_mln, parse_database
from tests.store.steps import CONFIG, step_texts


@pytest.fixture
def kb_path(tmp_path: Path, zhu2014: Path) -> Path:
    path = tmp_path / "robot.kb"
    KnowledgeBase.create(path, load_mln(zhu2014 / "affordance.mln"), CONFIG).close()
    return path


def _files(path: Path) -> dict[str, bytes]:
    """The bytes of the KB and of any SQLite side file, after every connection closed."""
    return {p.name: p.read_bytes() for p in sorted(path.parent.glob(path.name + "*"))}


def _step(zhu2014: Path) -> str:
    return next(iter(step_texts(zhu2014, 1, 1)[0].values()))


def _full(connection: sqlite3.Connection) -> None:
    (pages,) = connection.execute("PRAGMA page_count").fetchone()
    connection.execute(f"PRAGMA max_page_count = {pages}")


def _read_only(connection: sqlite3.Connection) -> None:
    connection.execute("PRAGMA query_only = 1")


@pytest.mark.parametrize(
    ("on_connect", "error", "message", "hint"),
    [
        # (A page limit on the connection: SQLite's "full" with free space on the disk.)
        (_full, KnowledgeBaseFullError, "reached its size limit", "raise the limit"),
        (_read_only, KnowledgeBaseReadOnlyError, "is read-only", "make .*robot.kb and its folder"),
    ],
    ids=["page-limit", "read-only"],
)
def test_a_failed_write_is_typed_and_changes_nothing(
    kb_path: Path,
    zhu2014: Path,
    on_connect: Callable[[sqlite3.Connection], None],
    error: type[KnowledgeBaseError],
    message: str,
    hint: str,
) -> None:
    before = _files(kb_path)
    text = _step(zhu2014)
    with KnowledgeBase.open(kb_path, hooks=StoreHooks(on_connect=on_connect)) as kb:
        with pytest.raises(error) as raised:
            kb.learn(evidence=[parse_database(text)])
        assert str(raised.value).startswith(f"{kb_path}: cannot finish writing a learn step: ")
        assert message in raised.value.message
        assert raised.value.hint is not None

        assert re.search(hint, raised.value.hint), raised.value.hint
        assert isinstance(raised.value, MlnclaError) and isinstance(raised.value, OSError)
        if error is KnowledgeBaseReadOnlyError:
            # (An undo to the current state stores a few hundred bytes: on a full disk
            # they may still fit in the file's last page.)
            with pytest.raises(error):
                kb.undo(0)
        assert kb.step == 0
    assert _files(kb_path) == before


def test_a_locked_knowledge_base_times_out_with_a_typed_error(kb_path: Path, zhu2014: Path) -> None:
    before = _files(kb_path)
    holder = sqlite3.connect(kb_path, isolation_level=None)
    holder.execute("BEGIN IMMEDIATE")
    try:
        with KnowledgeBase.open(kb_path, options=StoreOptions(timeout=0.05)) as kb:
            with pytest.raises(KnowledgeBaseBusyError, match="holds the knowledge base's write"):
                kb.learn(evidence=[parse_database(_step(zhu2014))])
            assert kb.step == 0  # readers are not blocked by the writer
    finally:
        holder.execute("ROLLBACK")
        holder.close()
    assert isinstance(KnowledgeBaseBusyError("x"), TimeoutError)
    assert _files(kb_path) == before


# Files of versions 1 to 3 held a snapshot in every step: written here with one snapshot
# per step, then the newer columns dropped.
_SNAPSHOTS = StoreOptions(snapshot_interval=1)


def _drop_checksums(connection: sqlite3.Connection) -> None:
    """Make a version-4 file of a version-5 one."""
    connection.execute("ALTER TABLE steps DROP COLUMN checksum")
    connection.execute("DELETE FROM meta WHERE key = 'checksum'")
    connection.execute("UPDATE meta SET value = '4' WHERE key = 'schema_version'")


def test_a_version_1_file_is_upgraded(kb_path: Path, zhu2014: Path) -> None:
    with KnowledgeBase.open(kb_path, options=_SNAPSHOTS) as kb:
        kb.learn(evidence=[parse_database(_step(zhu2014))])
        expected = kb.knowledge()
    connection = sqlite3.connect(kb_path, isolation_level=None)
    _drop_checksums(connection)
    connection.execute("ALTER TABLE steps DROP COLUMN depth")
    connection.execute("ALTER TABLE steps DROP COLUMN base")
    connection.execute("UPDATE meta SET value = '1' WHERE key = 'schema_version'")
    connection.close()
    with KnowledgeBase.open(kb_path) as kb:
        assert [e.base for e in kb.history()] == [None, 0]
        assert kb.knowledge() == expected
        assert kb.undo(0) == 2


def test_a_closed_knowledge_base_says_so(kb_path: Path) -> None:
    kb = KnowledgeBase.open(kb_path)
    kb.close()
    with pytest.raises(KnowledgeBaseError, match=r"robot\.kb is closed"):
        _ = kb.step


def test_bad_options_are_rejected() -> None:
    with pytest.raises(OptionError, match=r"StoreOptions\.retries must be an integer >= 0, got -1"):
        StoreOptions(retries=-1)
    with pytest.raises(OptionError, match=r"StoreOptions\.timeout must be a number >= 0, got -2"):
        StoreOptions(timeout=-2)
    with pytest.raises(OptionError, match="snapshot_interval must be an integer >= 1, got 0"):
        StoreOptions(snapshot_interval=0)
    with pytest.raises(OptionError, match="quick_check_bytes must be an integer >= 0, got -1"):
        StoreOptions(quick_check_bytes=-1)


def test_a_step_that_fails_before_its_commit_is_neither_stored_nor_cached(
    kb_path: Path, zhu2014: Path
) -> None:
    before = _files(kb_path)

    def fail(number: int) -> None:
        raise sqlite3.OperationalError("disk I/O error")

    with KnowledgeBase.open(kb_path, hooks=StoreHooks(before_commit=fail)) as kb:
        with pytest.raises(KnowledgeBaseError, match="cannot finish writing a learn step"):
            kb.learn(evidence=[parse_database(_step(zhu2014))])
        assert kb.step == 0
        with pytest.raises(KnowledgeBaseError, match="no step 1 in"):
            kb.knowledge(1)
    assert _files(kb_path) == before


def test_a_version_2_file_with_text_rows_is_read_and_upgraded(kb_path: Path, zhu2014: Path) -> None:
    import zlib

    with KnowledgeBase.open(kb_path, options=_SNAPSHOTS) as kb:
        kb.learn(evidence=[parse_database(_step(zhu2014))])
        expected, history = kb.knowledge(), kb.history()
    connection = sqlite3.connect(kb_path, isolation_level=None)
    _drop_checksums(connection)
    connection.execute("ALTER TABLE steps DROP COLUMN depth")
    rows = connection.execute("SELECT number, report, knowledge FROM steps").fetchall()
    assert all(isinstance(r, bytes) and isinstance(k, bytes) for _, r, k in rows)
    for number, report, knowledge in rows:  # as version 2 stored them: JSON text
        connection.execute(
            "UPDATE steps SET report = ?, knowledge = ? WHERE number = ?",
            (zlib.decompress(report).decode(), zlib.decompress(knowledge).decode(), number),
        )
    connection.execute("UPDATE meta SET value = '2' WHERE key = 'schema_version'")
    connection.close()
    with KnowledgeBase.open(kb_path) as kb:
        assert kb.knowledge() == expected
        assert [e.report for e in kb.history()] == [e.report for e in history]
    connection = sqlite3.connect(kb_path)
    (version,) = connection.execute(
        "SELECT value FROM meta WHERE key = 'schema_version'"
    ).fetchone()
    connection.close()
    assert version == "6"
