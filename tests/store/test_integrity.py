"""Checksums, the checks on opening, upgrades of older files, and verify_file."""

from __future__ import annotations

import json
import os
import shutil
import sqlite3
from pathlib import Path

import pytest

from mlncla.cli import main
from mlncla.errors import MlnclaError
from mlncla.knowledge import LearnerConfig
from mlncla.store import (
    KnowledgeBase,
    KnowledgeBaseDamagedError,
    KnowledgeBaseError,
    StoreOptions,
    verify_file,
)
from mlncla.store.rows import COLUMNS, pack, row_checksum, unpack
from mlncla.store.schema import write_meta_checksum
from mlncla.syntax import load_mln, parse_database
from tests.store.steps import CONFIG, step_texts


@pytest.fixture
def kb_path(tmp_path: Path, zhu2014: Path) -> Path:
    """Steps 0 (snapshot), 1 (delta), 2 (snapshot: interval 2), 3 (delta)."""
    path = tmp_path / "robot.kb"
    options = StoreOptions(snapshot_interval=2)
    mln = load_mln(zhu2014 / "affordance.mln")
    with KnowledgeBase.create(path, mln, CONFIG, options=options) as kb:
        for text in step_texts(zhu2014, 1, 3, size=1)[0].values():
            kb.learn(evidence=[parse_database(text)])
    return path


def _sql(path: Path, *statements: str, parameters: tuple[object, ...] = ()) -> None:
    connection = sqlite3.connect(path, isolation_level=None)
    for statement in statements:
        connection.execute(statement, parameters)
    connection.close()


def _reseal(path: Path, number: int) -> None:
    """Recompute step ``number``'s checksum, as a faulty build writing garbage would."""
    connection = sqlite3.connect(path, isolation_level=None)
    row = connection.execute(f"SELECT {COLUMNS} FROM steps WHERE number = ?", (number,)).fetchone()
    connection.execute(
        "UPDATE steps SET checksum = ? WHERE number = ?", (row_checksum(row[:-1]), number)
    )
    connection.close()


def _damage(path: Path) -> KnowledgeBaseDamagedError:
    with pytest.raises(KnowledgeBaseDamagedError) as raised:
        KnowledgeBase.open(path).close()
    error = raised.value
    assert isinstance(error, MlnclaError) and isinstance(error, OSError)
    assert error.hint == (
        f"restore {path} from a backup; 'mlncla kb verify {path}' lists every damaged step"
    )
    return error


def test_every_row_and_the_meta_table_carry_their_checksum(kb_path: Path) -> None:
    connection = sqlite3.connect(kb_path)
    rows = connection.execute(f"SELECT {COLUMNS} FROM steps ORDER BY number").fetchall()
    meta = dict(connection.execute("SELECT key, value FROM meta").fetchall())
    connection.close()
    assert [r[-1] for r in rows] == [row_checksum(r[:-1]) for r in rows]
    assert [r[7] for r in rows] == [0, 1, 0, 1]  # depth: snapshots and deltas
    assert meta["schema_version"] == "6" and len(meta["checksum"]) == 64


def test_a_changed_row_is_found_on_opening_and_on_reading(kb_path: Path) -> None:
    _sql(kb_path, "UPDATE steps SET created = 'yesterday' WHERE number = 3")
    assert _damage(kb_path).message.startswith(
        f"{kb_path} is damaged: step 3: checksum mismatch (the stored row is not what was "
        "written: SHA-256 "
    )
    _reseal(kb_path, 3)
    # An older step is checked when it is read (the open checks only the last one).
    _sql(kb_path, 'UPDATE steps SET inputs = \'{"x.db": "0"}\' WHERE number = 1')
    with KnowledgeBase.open(kb_path) as kb:
        assert kb.knowledge().category(1) is not None  # steps 2 and 3: step 1 is not read
        with pytest.raises(KnowledgeBaseDamagedError, match="is damaged: step 1: checksum"):
            kb.history()
        with pytest.raises(KnowledgeBaseDamagedError, match="is damaged: step 1: checksum"):
            kb.knowledge(1)


def test_a_row_that_does_not_decode_is_damage_even_with_its_checksum(kb_path: Path) -> None:
    _sql(kb_path, "UPDATE steps SET report = ? WHERE number = 3", parameters=(b"\x78\x9cjunk",))
    _reseal(kb_path, 3)
    message = _damage(kb_path).message
    assert message.startswith(f"{kb_path} is damaged: step 3: its report does not decode (")


def test_a_knowledge_row_that_does_not_parse_is_a_typed_error(
    kb_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    connection = sqlite3.connect(kb_path, isolation_level=None)
    (blob,) = connection.execute("SELECT knowledge FROM steps WHERE number = 2").fetchone()
    connection.close()
    from mlncla.store.rows import unpack

    snapshot = unpack(blob)
    snapshot["categories"][0]["templates"][0]["formula"] = "IsA(o, +c) =>> Nothing("
    _sql(kb_path, "UPDATE steps SET knowledge = ? WHERE number = 2", parameters=(pack(snapshot),))
    _reseal(kb_path, 2)
    assert main(["kb", "show", str(kb_path)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(
        f"error: {kb_path} is damaged: step 2: its knowledge (snapshot) does not rebuild ("
    )
    assert "<knowledge base>:" in err  # the parse error, positioned in the stored text
    snapshot["next_index"] = "many"
    _sql(kb_path, "UPDATE steps SET knowledge = ? WHERE number = 2", parameters=(pack(snapshot),))
    _reseal(kb_path, 2)
    assert main(["kb", "query", str(kb_path), "-e", os.devnull]) == 1
    assert "step 2: its knowledge (snapshot) does not rebuild" in capsys.readouterr().err


def test_a_configuration_that_does_not_parse_is_a_typed_error(
    kb_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    connection = sqlite3.connect(kb_path, isolation_level=None)
    connection.execute(
        "UPDATE meta SET value = '{\"strategy\": \"balanced\",' WHERE key = 'config'"
    )
    write_meta_checksum(connection)
    connection.close()
    assert main(["kb", "show", str(kb_path)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"error: {kb_path} is damaged: the configuration: it does not parse (")
    _sql(kb_path, "UPDATE meta SET value = '{\"strategy\": \"balanced\"}' WHERE key = 'config'")
    assert main(["kb", "learn", str(kb_path), "--db", os.devnull]) == 1
    assert "is damaged: the meta table (schema version, configuration): checksum mismatch" in (
        capsys.readouterr().err
    )


def test_missing_tables_and_steps_and_an_empty_file(kb_path: Path, tmp_path: Path) -> None:
    copy = tmp_path / "copy.kb"
    shutil.copy(kb_path, copy)
    _sql(copy, "DELETE FROM steps")
    assert _damage(copy).message.endswith("table steps: it holds no step (not even step 0)")
    _sql(copy, "DROP TABLE steps")
    assert _damage(copy).message == f"{copy} is damaged: table steps: missing"
    empty = tmp_path / "empty.kb"
    empty.write_bytes(b"")
    assert _damage(empty).message.endswith(
        "the file: it is empty (0 bytes): truncated, or never written"
    )
    foreign = tmp_path / "foreign.sqlite"
    _sql(foreign, "CREATE TABLE notes (text TEXT)")
    with pytest.raises(KnowledgeBaseError, match="is not an mlncla knowledge base") as raised:
        KnowledgeBase.open(foreign)
    assert not isinstance(raised.value, KnowledgeBaseDamagedError)


def test_a_truncated_file_with_its_wal_beside_is_damage_not_a_traceback(
    tmp_path: Path, zhu2014: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A process killed before its last connection closed leaves the steps in robot.kb-wal;
    # the main file is then cut short. (Before checksums: 'kb history' printed the steps
    # and 'kb show' was a zlib traceback.)
    path = tmp_path / "robot.kb"
    KnowledgeBase.create(path, load_mln(zhu2014 / "affordance.mln"), CONFIG).close()
    kb = KnowledgeBase.open(path)
    kb.learn(evidence=[parse_database(next(iter(step_texts(zhu2014, 1, 1)[0].values())))])
    copy = tmp_path / "copy.kb"
    for suffix in ("", "-wal"):  # the files as a kill would leave them
        shutil.copy(f"{path}{suffix}", f"{copy}{suffix}")
    kb.close()
    os.truncate(copy, copy.stat().st_size * 3 // 4)
    for command in ("history", "show"):
        assert main(["kb", command, str(copy)]) == 1
        captured = capsys.readouterr()
        assert captured.out == ""
        assert captured.err.startswith(f"error: {copy} is damaged: "), captured.err


# -- upgrades -------------------------------------------------------------------------------


def _as_version_4(path: Path) -> None:
    _sql(
        path,
        "ALTER TABLE steps DROP COLUMN checksum",
        "DELETE FROM meta WHERE key = 'checksum'",
        "UPDATE meta SET value = '4' WHERE key = 'schema_version'",
    )


def test_a_version_4_file_is_upgraded_with_checksums_and_then_checked(kb_path: Path) -> None:
    with KnowledgeBase.open(kb_path) as kb:
        expected = [kb.knowledge(n) for n in range(4)]
    _as_version_4(kb_path)
    result = verify_file(kb_path)  # verify writes nothing, so it cannot checksum
    assert result.sound and not result.checksummed
    with KnowledgeBase.open(kb_path) as kb:
        assert [kb.knowledge(n) for n in range(4)] == expected
    assert verify_file(kb_path).checksummed
    _sql(kb_path, "UPDATE steps SET kind = 'undo' WHERE number = 3")
    assert "step 3: checksum mismatch" in _damage(kb_path).message


def _as_version_5(path: Path) -> None:
    """What version 5 wrote: the same tables and rows (its triplets had no AdaGrad sums)."""
    connection = sqlite3.connect(path, isolation_level=None)
    connection.execute("UPDATE meta SET value = '5' WHERE key = 'schema_version'")
    write_meta_checksum(connection)
    connection.close()


def test_a_version_5_file_opens_upgraded_and_an_online_step_then_keeps_its_sums(
    tmp_path: Path, zhu2014: Path
) -> None:
    path = tmp_path / "old.kb"
    config = LearnerConfig(strategy="online", query=("HasAffordance",))
    steps = [parse_database(t) for t in step_texts(zhu2014, 1, 3, size=2)[0].values()]
    mln = load_mln(zhu2014 / "affordance.mln")
    with KnowledgeBase.create(path, mln, config) as kb:
        kb.learn(evidence=[steps[0]])
        stored = kb.knowledge()
    # A version-5 file of an online learner: its triplets hold no sums of squares.
    connection = sqlite3.connect(path, isolation_level=None)
    for number, knowledge in connection.execute("SELECT number, knowledge FROM steps").fetchall():
        data = unpack(knowledge)
        for category in data.get("categories", ()):
            category["triplets"] = [t[:4] for t in category["triplets"]]
        connection.execute("UPDATE steps SET knowledge = ? WHERE number = ?", (pack(data), number))
    connection.close()
    for number in (0, 1):
        _reseal(path, number)
    _as_version_5(path)
    assert verify_file(path).checksummed  # version 5 rows carry checksums already
    with KnowledgeBase.open(path) as kb:
        old = kb.knowledge()
        assert [t.weight for c in old.categories for t in c.triplets.values()] == [
            t.weight for c in stored.categories for t in c.triplets.values()
        ]
        assert all(t.accumulator is None for c in old.categories for t in c.triplets.values())
        kb.learn(evidence=[steps[1]])
    connection = sqlite3.connect(path)
    assert connection.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone() == (
        "6",
    )
    connection.close()
    result = verify_file(path)
    assert result.sound and result.checksummed
    with KnowledgeBase.open(path) as kb:
        sums = [t.accumulator for c in kb.knowledge().categories for t in c.triplets.values()]
    assert any(s is not None and s > 0 for s in sums)


def test_an_upgrade_does_not_vouch_for_a_row_that_does_not_decode(kb_path: Path) -> None:
    _as_version_4(kb_path)
    _sql(kb_path, "UPDATE steps SET knowledge = ? WHERE number = 1", parameters=(b"garbage",))
    before = kb_path.read_bytes()
    message = _damage(kb_path).message
    assert message.startswith(f"{kb_path} is damaged: step 1: its knowledge does not decode (")
    assert kb_path.read_bytes() == before  # the upgrade was rolled back
    connection = sqlite3.connect(kb_path)
    assert connection.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone() == (
        "4",
    )
    connection.close()


# -- verify ---------------------------------------------------------------------------------


def test_verify_goes_on_after_damage_and_a_snapshot_restarts_the_rebuild(kb_path: Path) -> None:
    assert verify_file(kb_path).sound
    _sql(kb_path, "UPDATE steps SET depth = 7 WHERE number = 0")
    result = verify_file(kb_path)
    assert not result.sound and result.problems == ()
    assert [s.number for s in result.steps if not s.sound] == [0, 1]
    assert result.steps[0].problem is not None
    assert result.steps[0].problem.startswith("checksum mismatch")
    assert result.steps[1].problem == (
        "its knowledge cannot be rebuilt: it is a delta on step 0, which is damaged"
    )
    assert result.steps[2].stored == "snapshot" and result.steps[3].sound
    data = result.to_json()
    assert json.loads(json.dumps(data)) == data and data["sound"] is False


def test_verify_names_a_gap_in_the_steps_and_a_wrong_base(kb_path: Path) -> None:
    _sql(kb_path, "DELETE FROM steps WHERE number = 1")
    result = verify_file(kb_path)
    assert result.problems == ("table steps: steps [1] are missing",)
    _sql(kb_path, "UPDATE steps SET base = 0 WHERE number = 3")
    _reseal(kb_path, 3)
    assert verify_file(kb_path).steps[-1].problem == "its base is 0, not 2"


def test_verify_of_a_missing_file_or_a_foreign_one(tmp_path: Path) -> None:
    with pytest.raises(KnowledgeBaseError, match="no knowledge base at"):
        verify_file(tmp_path / "missing.kb")
    foreign = tmp_path / "foreign.sqlite"
    _sql(foreign, "CREATE TABLE notes (text TEXT)")
    with pytest.raises(KnowledgeBaseError, match="is not an mlncla knowledge base"):
        verify_file(foreign)


def _orphan_page(path: Path) -> None:
    """Append a page no table uses (and count it in the header): every row still reads
    well, only SQLite's quick check sees it."""
    data = bytearray(path.read_bytes())
    page_size = int.from_bytes(data[16:18], "big")
    pages = int.from_bytes(data[28:32], "big")
    assert len(data) == pages * page_size
    data[28:32] = (pages + 1).to_bytes(4, "big")
    path.write_bytes(bytes(data) + bytes(page_size))


def test_the_quick_check_on_opening_is_bounded_by_the_file_size(kb_path: Path) -> None:
    _orphan_page(kb_path)
    message = _damage(kb_path).message
    assert message.startswith(f"{kb_path} is damaged: the SQLite file: SQLite's quick check ")
    assert "is never used" in message
    # Above StoreOptions.quick_check_bytes only the meta table is checked on opening; the
    # steps are checked as they are read (sound here), and verify checks the whole file.
    with KnowledgeBase.open(kb_path, options=StoreOptions(quick_check_bytes=0)) as kb:
        assert kb.step == 3 and len(kb.history()) == 4
    result = verify_file(kb_path)
    assert not result.sound and all(step.sound for step in result.steps)
    assert "is never used" in result.problems[0]
