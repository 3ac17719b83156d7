"""``mlncla kb learn --wait SECONDS``: wait for another process's write lock, up to a limit."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from mlncla.cli import main
from mlncla.store import KnowledgeBase
from mlncla.syntax import load_mln
from tests.store.steps import CONFIG

# Another process holds the write lock (as a writer in the middle of a step does) for
# argv[2] seconds after saying so.
_HOLDER = """
import sqlite3, sys, time
connection = sqlite3.connect(sys.argv[1], isolation_level=None)
connection.execute("BEGIN IMMEDIATE")
print("locked", flush=True)
time.sleep(float(sys.argv[2]))
connection.execute("ROLLBACK")
"""


@pytest.fixture
def kb_path(tmp_path: Path, zhu2014: Path) -> Path:
    path = tmp_path / "robot.kb"
    KnowledgeBase.create(path, load_mln(zhu2014 / "affordance.mln"), CONFIG).close()
    return path


@pytest.fixture
def step(tmp_path: Path) -> Path:
    path = tmp_path / "step.db"
    path.write_text("IsA(Cat, Animal)\nHasVisualAttribute(Cat, Furry)\nHasAffordance(Cat, Feed)\n")
    return path


@contextmanager
def _locked(path: Path, seconds: float) -> Iterator[float]:
    """Hold ``path``'s write lock in another process; yields when it was taken."""
    holder = subprocess.Popen(
        [sys.executable, "-c", _HOLDER, str(path), str(seconds)],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout is not None
        assert holder.stdout.readline().strip() == "locked"
        yield time.monotonic()
    finally:
        holder.kill()
        holder.wait()
        assert holder.stdout is not None
        holder.stdout.close()


def test_learn_waits_for_the_lock_and_then_writes_its_step(
    kb_path: Path, step: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with _locked(kb_path, 1.5) as taken:
        status = main(["kb", "learn", str(kb_path), "--db", str(step), "--wait", "30"])
        waited = time.monotonic() - taken
    assert status == 0, capsys.readouterr().err
    assert capsys.readouterr().out.startswith("step 1: ")
    assert waited >= 1.4  # it did wait for the other process to let go
    with KnowledgeBase.open(kb_path) as kb:
        assert kb.step == 1


def test_learn_gives_up_after_waiting_the_seconds_given(
    kb_path: Path, step: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = kb_path.read_bytes()
    with _locked(kb_path, 60):
        started = time.monotonic()
        status = main(["kb", "learn", str(kb_path), "--db", str(step), "--wait", "0.5"])
        elapsed = time.monotonic() - started
        assert status == 1
        err = capsys.readouterr().err
        assert err.startswith(
            f"error: {kb_path}: cannot finish writing a learn step: another process or thread "
            "holds the knowledge base's write lock (database is locked); waited 0.5 s\n"
        ), err
        assert "'mlncla kb learn --wait SECONDS'" in err
        # Computing the step (before asking for the lock) is not counted as waiting; a
        # coarse bound: far less than the 30 s it waited before --wait.
        assert elapsed < 10
        status = main(["kb", "learn", str(kb_path), "--db", str(step), "--wait", "0"])
        assert status == 1
        assert "waited 0 s" in capsys.readouterr().err
    assert kb_path.read_bytes() == before


@pytest.mark.parametrize("value", ["-1", "soon", "nan", "inf"])
def test_a_wait_that_is_not_a_number_of_seconds_is_refused(
    kb_path: Path, step: Path, value: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as raised:
        main(["kb", "learn", str(kb_path), "--db", str(step), "--wait", value])
    assert raised.value.code == 2
    assert f"expected a number of seconds >= 0, got '{value}'" in capsys.readouterr().err
