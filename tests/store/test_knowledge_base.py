from __future__ import annotations

import signal
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from mlncla.cli import main
from mlncla.knowledge import LearnerConfig, Triplet
from mlncla.knowledge import learner as learner_module
from mlncla.store import (
    KnowledgeBase,
    KnowledgeBaseError,
    StoreHooks,
    knowledge_from_json,
    knowledge_to_json,
)
from mlncla.syntax import load_database, load_mln
from tests.knowledge.test_learner import batches

CONFIG = LearnerConfig(strategy="balanced", query=("HasAffordance",))


@pytest.fixture
def kb_path(tmp_path: Path, zhu2014: Path) -> Path:
    path = tmp_path / "robot.kb"
    with KnowledgeBase.create(path, load_mln(zhu2014 / "affordance.mln"), CONFIG) as kb:
        kb.learn(evidence=[batches(zhu2014)[0]], inputs={"step1.db": "x"})
    return path


def _snapshot(path: Path, capsys: pytest.CaptureFixture[str]) -> str:
    capsys.readouterr()
    assert main(["kb", "show", str(path)]) == 0
    assert main(["kb", "history", str(path)]) == 0
    return capsys.readouterr().out


def test_round_trip_is_exact(kb_path: Path) -> None:
    with KnowledgeBase.open(kb_path) as kb:
        knowledge = kb.knowledge()
        assert kb.step == 1 and kb.config == CONFIG
    again = knowledge_from_json(knowledge_to_json(knowledge))
    assert again == knowledge
    weights = [t.weight for c in knowledge.categories for t in c.triplets.values()]
    assert any(w != round(w, 12) for w in weights)  # full float64 precision survives


def test_history_undo_and_export(kb_path: Path, tmp_path: Path, zhu2014: Path) -> None:
    with KnowledgeBase.open(kb_path) as kb:
        kb.learn(evidence=[batches(zhu2014)[1]])
        after_two = kb.knowledge()
        kb.undo(1)
        assert kb.step == 3
        assert kb.knowledge() == kb.knowledge(1) != after_two
        kinds = [e.kind for e in kb.history()]
        assert kinds == ["init", "learn", "learn", "undo"]
        with pytest.raises(KnowledgeBaseError, match="no step 9"):
            kb.undo(9)
    out = tmp_path / "kb.mln"
    assert main(["kb", "export", str(kb_path), "-o", str(out)]) == 0
    assert len(load_mln(out)) == 1414


def test_bad_input_leaves_the_kb_byte_identical(
    kb_path: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    before = _snapshot(kb_path, capsys)
    undeclared = tmp_path / "undeclared.db"
    undeclared.write_text("IsA(Cat, Animal)\nHasColour(Cat, Black)\n")
    assert main(["kb", "learn", str(kb_path), "--db", str(undeclared)]) == 1
    assert "undeclared.db:2:1: predicate 'HasColour' is not declared" in capsys.readouterr().err
    malformed = tmp_path / "malformed.db"
    malformed.write_text("IsA(Cat, Animal\n")
    assert main(["kb", "learn", str(kb_path), "--db", str(malformed)]) == 1
    assert "malformed.db:1:" in capsys.readouterr().err

    def explode(*args: object, **kwargs: object) -> None:
        raise RuntimeError("injected failure in the middle of a step")

    monkeypatch.setattr(learner_module, "evidence_counts", explode)
    step = tmp_path / "step.db"
    step.write_text("IsA(Cat, Animal)\nHasAffordance(Cat, Grasp)\n")
    with KnowledgeBase.open(kb_path) as kb, pytest.raises(RuntimeError, match="injected"):
        kb.learn(evidence=[load_database(step)])
    assert _snapshot(kb_path, capsys) == before


_PAUSED_WRITER = """
import sys, time
from mlncla.store import KnowledgeBase, StoreHooks
from mlncla.syntax import load_database

def pause(number):
    print(f"step {number} written, pausing before commit", file=sys.stderr, flush=True)
    time.sleep(30)

with KnowledgeBase.open(sys.argv[1], hooks=StoreHooks(before_commit=pause)) as kb:
    kb.learn(evidence=[load_database(sys.argv[2])])
"""


def test_sigkill_mid_step_leaves_the_previous_step(kb_path: Path, tmp_path: Path) -> None:
    step = tmp_path / "step.db"
    step.write_text("IsA(Cat, Animal)\nHasAffordance(Cat, Grasp)\n")
    process = subprocess.Popen(
        [sys.executable, "-c", _PAUSED_WRITER, str(kb_path), str(step)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    # The hook runs when the step's row is written and the transaction still open.
    assert process.stderr is not None
    line = process.stderr.readline().decode()
    assert "step 2 written, pausing before commit" in line, line
    assert process.poll() is None
    process.send_signal(signal.SIGKILL)
    process.wait()
    process.stderr.close()
    with KnowledgeBase.open(kb_path) as kb:
        assert kb.step == 1
        assert [e.kind for e in kb.history()] == ["init", "learn"]


def test_the_before_commit_hook_sees_the_uncommitted_step(kb_path: Path, zhu2014: Path) -> None:
    seen = []

    def look(number: int) -> None:
        with KnowledgeBase.open(kb_path) as other:  # another connection: not committed yet
            seen.append((number, other.step))

    with KnowledgeBase.open(kb_path, hooks=StoreHooks(before_commit=look)) as kb:
        kb.learn(evidence=[batches(zhu2014)[1]])
        assert kb.step == 2
    assert seen == [(2, 1)]


def test_schema_version_and_foreign_files(tmp_path: Path, kb_path: Path) -> None:
    connection = sqlite3.connect(kb_path)
    connection.execute("UPDATE meta SET value = '99' WHERE key = 'schema_version'")
    connection.commit()
    connection.close()
    with pytest.raises(KnowledgeBaseError, match="schema version 99, this mlncla reads version 6"):
        KnowledgeBase.open(kb_path)
    text = tmp_path / "notes.txt"
    text.write_text("not a database")
    with pytest.raises(KnowledgeBaseError, match="is not an mlncla knowledge base"):
        KnowledgeBase.open(text)
    with pytest.raises(KnowledgeBaseError, match="no knowledge base at"):
        KnowledgeBase.open(tmp_path / "missing.kb")
    with pytest.raises(KnowledgeBaseError, match="already exists"):
        KnowledgeBase.create(
            text, load_mln(Path(__file__).parents[1] / "golden/conformance/coin/model.mln")
        )


def test_cli_init_learn_query(
    tmp_path: Path, zhu2014: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "cli.kb"
    assert (
        main(
            [
                "kb",
                "init",
                str(path),
                "--mln",
                str(zhu2014 / "affordance.mln"),
                "--query",
                "HasAffordance",
            ]
        )
        == 0
    )
    assert "4 categories, 1,414 formulas" in capsys.readouterr().out
    step = tmp_path / "step.db"
    step.write_text("IsA(Cat, Animal)\nHasVisualAttribute(Cat, Furry)\nHasAffordance(Cat, Feed)\n")
    assert main(["kb", "learn", str(path), "--db", str(step)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("step 1: weights learning; categories touched 1, 2, 3, 4")
    assert (
        main(
            [
                "kb",
                "query",
                str(path),
                "-e",
                str(zhu2014 / "test.db"),
                "--explain",
                "HasAffordance(Cat,Feed)",
            ]
        )
        == 0
    )
    captured = capsys.readouterr()
    assert len(captured.out.splitlines()) == 330
    assert "HasAffordance(Cat,Feed): P = " in captured.err
    assert main(["kb", "show", str(path)]) == 0
    shown = capsys.readouterr().out
    assert "[1] domains {affordance, category, object}: 814 triplets" in shown
    assert shown.count("\n  [") == 4


def test_unknown_mln_file_in_a_step_is_an_error(
    kb_path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "new.mln"
    bad.write_text("HasColour(object, colour)\n1.0 HasColour(o, +c) => HasAffordanc(o, Grasp)\n")
    assert main(["kb", "learn", str(kb_path), "--mln", str(bad)]) == 1
    assert "did you mean 'HasAffordance'?" in capsys.readouterr().err


def test_a_learn_step_with_only_new_formulas(kb_path: Path, tmp_path: Path) -> None:
    new = tmp_path / "new.mln"
    new.write_text(
        "colour = {Black}\nHasColour(object, colour)\nHasColour(o, +c) => HasAffordance(o, +a)\n"
    )
    with KnowledgeBase.open(kb_path) as kb:
        mln = load_mln(new, signature=kb.knowledge().signature)
        report = kb.learn(mln)
        assert report.mode == "none"
        # index 5 went to formula 5's category, merged into 1 at creation: never reused
        assert report.categories_created == (6,)
        assert report.unknown["predicates"] == ["HasColour"]
        added = [r for r in report.formulas if r.kept == "added"]
        assert len(added) == 15 and all(r.count_after == 0 for r in added)
        triplets = kb.knowledge().category(6).triplets
        assert set(triplets.values()) == {Triplet(0.0, 0.0)}


def test_kb_init_stores_the_stored_weights_prior_and_show_says_so(
    tmp_path: Path, zhu2014: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = str(zhu2014 / "affordance.mln")
    default, zero = tmp_path / "default.kb", tmp_path / "zero.kb"
    assert main(["kb", "init", str(default), "--mln", model, "--query", "HasAffordance"]) == 0
    args = ["--prior-mean", "zero", "--prior-stdev", "1.5"]
    assert main(["kb", "init", str(zero), "--mln", model, "--query", "HasAffordance", *args]) == 0
    with KnowledgeBase.open(default) as kb:
        assert kb.config.prior_mean == "stored" and kb.config.prior_stdev is None
    with KnowledgeBase.open(zero) as kb:
        assert kb.config.prior_mean == "zero" and kb.config.prior_stdev == 1.5
    capsys.readouterr()
    assert main(["kb", "show", str(default)]) == 0
    assert "prior N(stored weight, stdev 2 / 100)" in capsys.readouterr().out
    assert main(["kb", "show", str(zero)]) == 0
    assert "prior N(0, stdev 1.5)" in capsys.readouterr().out
