"""A damaged knowledge base is an error on every ``kb`` command, never an answer.

The knowledge base has 4 steps (step 0 and three steps of 5 new objects each, on the
bundled zhu2014 data). It is damaged by truncating it at 10 random lengths (seeded), at
98 % of its size (where ``kb query`` once printed 0.5 for every atom and ``kb show`` a
weight of 0 for every formula), and by flipping one byte inside a step's stored payload.
"""

from __future__ import annotations

import io
import os
import random
import shutil
import sqlite3
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest

from mlncla.cli import main
from mlncla.store import KnowledgeBase
from mlncla.syntax import load_mln, parse_database
from tests.store.steps import CONFIG, step_texts

_RANDOM_LENGTHS = 10


@pytest.fixture(scope="module")
def sound_kb(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from mlncla.datasets import dataset_path

    zhu2014 = dataset_path("zhu2014")
    path = tmp_path_factory.mktemp("sound") / "robot.kb"
    with KnowledgeBase.create(path, load_mln(zhu2014 / "affordance.mln"), CONFIG) as kb:
        for name, text in step_texts(zhu2014, 1, 3)[0].items():
            kb.learn(evidence=[parse_database(text)], inputs={name: text})
    assert not Path(f"{path}-wal").exists()  # closed cleanly: one file holds it all
    return path


def _lengths(size: int) -> list[int]:
    return sorted(random.Random(20).sample(range(1, size), _RANDOM_LENGTHS))


def _payload_offset(path: Path, step: int, column: str) -> int:
    """Where the first bytes of a step's stored ``column`` sit in the file."""
    connection = sqlite3.connect(path)
    (value,) = connection.execute(
        f"SELECT {column} FROM steps WHERE number = ?", (step,)
    ).fetchone()
    connection.close()
    data = path.read_bytes()
    offset = data.find(value[:48])
    assert offset > 0 and data.find(value[:48], offset + 1) == -1
    return offset


def _flip(path: Path, offset: int) -> None:
    data = bytearray(path.read_bytes())
    data[offset] ^= 0x20
    path.write_bytes(bytes(data))


def _commands(kb: Path, zhu2014: Path, out: Path) -> dict[str, list[str]]:
    evidence, step = out.parent / "cat.db", out.parent / "step.db"
    evidence.write_text("IsA(Cat, Animal)\nHasVisualAttribute(Cat, Furry)\n")
    step.write_text("IsA(Cat, Animal)\nHasVisualAttribute(Cat, Furry)\nHasAffordance(Cat, Feed)\n")
    return {
        "show": ["kb", "show", str(kb)],
        "history": ["kb", "history", str(kb)],
        "query": ["kb", "query", str(kb), "-e", str(evidence)],
        "export": ["kb", "export", str(kb), "-o", str(out)],
        "learn": ["kb", "learn", str(kb), "--db", str(step)],
        "undo": ["kb", "undo", str(kb), "--to", "0"],
        "verify": ["kb", "verify", str(kb)],
    }


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        status = main(argv)
    return status, out.getvalue(), err.getvalue()


def _assert_refused_everywhere(
    kb: Path, zhu2014: Path, tmp_path: Path, words: str, step: int | None = None
) -> None:
    """Every command exits 1 with the damage named (``words``, and the step if given)."""
    before = kb.read_bytes()
    output = tmp_path / "exported.mln"
    commands = _commands(kb, zhu2014, output)
    assert tuple(commands) == _COMMANDS
    for command, argv in commands.items():
        status, out, err = _run(argv)
        assert status == 1, (command, status, out[:300], err[:300])
        assert "Traceback" not in err
        if command == "verify":
            assert out.splitlines()[-1].startswith(f"{kb}: damaged ("), out[-300:]
            assert words in out, out[:500]
            if step is not None:
                line = out.splitlines()[step]
                assert line.startswith(f"{step:>4}  ") and "DAMAGED: " + words in line, line
            continue
        assert out == "", (command, out[:300])  # no result, not even a partial one
        assert err.startswith(f"error: {kb} is damaged: "), (command, err[:300])
        assert words in err, (command, err[:500])
        if step is not None:
            assert f"is damaged: step {step}: {words}" in err, (command, err[:500])
    assert not output.exists()
    assert kb.read_bytes() == before  # learn and undo wrote nothing


_COMMANDS = ("show", "history", "query", "export", "learn", "undo", "verify")


@pytest.mark.parametrize("command", _COMMANDS)
def test_a_sound_knowledge_base_answers_every_command(
    sound_kb: Path, zhu2014: Path, tmp_path: Path, command: str
) -> None:
    kb = tmp_path / "robot.kb"
    shutil.copy(sound_kb, kb)
    status, out, err = _run(_commands(kb, zhu2014, tmp_path / "out.mln")[command])
    assert status == 0, err
    assert out


@pytest.mark.parametrize("index", range(_RANDOM_LENGTHS + 1))
def test_a_truncated_knowledge_base_is_an_error_on_every_command(
    sound_kb: Path, zhu2014: Path, tmp_path: Path, index: int
) -> None:
    size = sound_kb.stat().st_size
    length = (*_lengths(size), int(size * 0.98))[index]
    kb = tmp_path / "robot.kb"
    shutil.copy(sound_kb, kb)
    os.truncate(kb, length)
    _assert_refused_everywhere(kb, zhu2014, tmp_path, "cut short")


@pytest.mark.parametrize(
    ("step", "column"), [(3, "knowledge"), (1, "knowledge"), (3, "report"), (0, "knowledge")]
)
def test_a_flipped_byte_in_a_step_payload_names_the_step_on_every_command(
    sound_kb: Path, zhu2014: Path, tmp_path: Path, step: int, column: str
) -> None:
    kb = tmp_path / "robot.kb"
    shutil.copy(sound_kb, kb)
    _flip(kb, _payload_offset(kb, step, column) + 40)
    # Step 3 is the last; steps 2, 1 and 0 are the deltas and the snapshot it is read from.
    _assert_refused_everywhere(kb, zhu2014, tmp_path, "checksum mismatch", step)


def test_verify_lists_the_damaged_step_and_the_steps_that_cannot_be_rebuilt(
    sound_kb: Path, tmp_path: Path
) -> None:
    kb = tmp_path / "robot.kb"
    shutil.copy(sound_kb, kb)
    _flip(kb, _payload_offset(kb, 2, "knowledge") + 40)
    status, out, _ = _run(["kb", "verify", str(kb)])
    assert status == 1
    lines = out.splitlines()
    assert lines[0].split() == ["0", "init", "snapshot", "ok"]
    assert lines[1].split() == ["1", "learn", "delta", "on", "step", "0", "ok"]
    assert lines[2].startswith("   2  learn  delta on step 1   DAMAGED: checksum mismatch")
    assert "DAMAGED: its knowledge cannot be rebuilt: it is a delta on step 2" in lines[3]
    assert lines[4] == f"{kb}: damaged (steps 2, 3)"


def test_verify_of_a_sound_knowledge_base_exits_0_in_text_and_json(
    sound_kb: Path, tmp_path: Path
) -> None:
    import json

    status, out, _ = _run(["kb", "verify", str(sound_kb)])
    assert status == 0
    assert out.splitlines()[-1] == (
        f"{sound_kb}: sound: quick check, checksums, decoding and rebuilding of all 4 steps passed"
    )
    status, out, _ = _run(["kb", "verify", str(sound_kb), "--format", "json"])
    assert status == 0
    report = json.loads(out)
    assert report["sound"] is True and report["problems"] == []
    assert [s["stored"] for s in report["steps"]] == [
        "snapshot",
        "delta on step 0",
        "delta on step 1",
        "delta on step 2",
    ]
    assert all(s["problem"] is None for s in report["steps"])

    kb = tmp_path / "robot.kb"
    shutil.copy(sound_kb, kb)
    _flip(kb, _payload_offset(kb, 3, "report") + 40)
    status, out, _ = _run(["kb", "verify", str(kb), "--format", "json"])
    report = json.loads(out)
    assert status == 1 and report["sound"] is False
    assert [s["step"] for s in report["steps"] if s["problem"]] == [3]
    assert report["steps"][3]["problem"].startswith("checksum mismatch")
