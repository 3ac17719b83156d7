"""Concurrent writers on one knowledge base: every step is kept, the result is serial."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

import pytest

from mlncla.knowledge import CumulativeLearner
from mlncla.store import KnowledgeBase, StepConflictError, StoreOptions
from mlncla.store import knowledge_base as knowledge_base_module
from mlncla.syntax import load_mln, parse_database
from tests.store.steps import CONFIG, objects_of, serial_replay, step_texts

WRITERS, STEPS = 4, 5


@pytest.fixture
def empty_kb(tmp_path: Path, zhu2014: Path) -> Path:
    path = tmp_path / "shared.kb"
    KnowledgeBase.create(path, load_mln(zhu2014 / "affordance.mln"), CONFIG).close()
    return path


def _check_serial(path: Path, plans: list[dict[str, str]]) -> None:
    texts = {name: text for plan in plans for name, text in plan.items()}
    with KnowledgeBase.open(path) as kb:
        history = kb.history()
        learned = history[1:]
        assert [e.number for e in history] == list(range(len(texts) + 1))
        assert [e.base for e in learned] == [e.number - 1 for e in learned]
        order = [next(iter(e.inputs)) for e in learned]
        assert sorted(order) == sorted(texts)
        # each writer's steps in its own order
        for plan in plans:
            assert [n for n in order if n in plan] == list(plan)
        known = set(kb.knowledge().signature.domain("object").constants)
        assert set().union(*(objects_of(t) for t in texts.values())) <= known
        replay = serial_replay(kb.knowledge(0), order, texts)
        for entry, expected in zip(learned, replay, strict=True):
            assert kb.knowledge(entry.number) == expected, f"step {entry.number}"


def test_processes_on_one_file_keep_every_step(
    empty_kb: Path, tmp_path: Path, zhu2014: Path
) -> None:
    plans = step_texts(zhu2014, WRITERS, STEPS)
    go = tmp_path / "go"
    processes = []
    for w, plan in enumerate(plans):
        plan_path = tmp_path / f"plan{w}.json"
        plan_path.write_text(json.dumps(plan))
        writer = [sys.executable, str(Path(__file__).with_name("steps.py"))]
        processes.append(
            subprocess.Popen(
                [*writer, str(empty_kb), str(plan_path), str(go)],
                stderr=subprocess.PIPE,
                cwd=Path(__file__).parents[2],
            )
        )
    go.touch()
    for process in processes:
        _, err = process.communicate(timeout=120)
        assert process.returncode == 0, err.decode()
    _check_serial(empty_kb, plans)


def test_threads_on_one_knowledge_base_keep_every_step(empty_kb: Path, zhu2014: Path) -> None:
    plans = step_texts(zhu2014, WRITERS, STEPS)
    errors: list[BaseException] = []
    barrier = threading.Barrier(WRITERS)
    with KnowledgeBase.open(empty_kb) as kb:

        def write(plan: dict[str, str]) -> None:
            try:
                barrier.wait()
                for name, text in plan.items():
                    kb.learn(evidence=[parse_database(text, path=name)], inputs={name: text})
            except BaseException as error:  # reported by the main thread
                errors.append(error)

        threads = [threading.Thread(target=write, args=(plan,)) for plan in plans]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(timeout=120)
    assert not errors, errors
    _check_serial(empty_kb, plans)


def test_threads_on_one_cumulative_learner_lose_no_step(
    zhu2014: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from mlncla.knowledge import cumulative as learner_module

    plans = step_texts(zhu2014, WRITERS, STEPS)
    model = load_mln(zhu2014 / "affordance.mln")
    learner = CumulativeLearner.from_mln(model, CONFIG)
    barrier = threading.Barrier(WRITERS)
    applied: list[list[Any]] = []  # the steps' databases, in the order they were applied
    original = learner_module.learning_step

    def recording(knowledge: Any, config: Any, mln: Any, databases: Any) -> Any:
        applied.append(list(databases))
        return original(knowledge, config, mln, databases)

    monkeypatch.setattr(learner_module, "learning_step", recording)

    def write(plan: dict[str, str]) -> None:
        barrier.wait()
        for text in plan.values():
            learner.learn(evidence=parse_database(text))

    threads = [threading.Thread(target=write, args=(plan,)) for plan in plans]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=120)
    known = set(learner.knowledge.signature.domain("object").constants)
    for plan in plans:
        for text in plan.values():
            assert objects_of(text) <= known
    assert len(applied) == WRITERS * STEPS
    monkeypatch.setattr(learner_module, "learning_step", original)
    serial = CumulativeLearner.from_mln(model, CONFIG)
    for databases in applied:
        serial.learn(evidence=databases)
    assert serial.knowledge == learner.knowledge


def _overtake(monkeypatch: pytest.MonkeyPatch, kb_path: Path, times: int) -> None:
    """The first ``times`` learning steps are overtaken: while each is computed, another
    connection appends a step."""
    original = knowledge_base_module.learning_step
    calls = []

    def overtaken(*args: Any, **kwargs: Any) -> Any:
        result = original(*args, **kwargs)
        calls.append(1)
        if len(calls) <= times:
            with KnowledgeBase.open(kb_path) as other:
                other.undo(0)
        return result

    monkeypatch.setattr(knowledge_base_module, "learning_step", overtaken)


def test_an_overtaken_step_is_recomputed_on_the_new_last_step(
    empty_kb: Path, zhu2014: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (plan,) = step_texts(zhu2014, 1, 1)
    ((name, text),) = plan.items()
    _overtake(monkeypatch, empty_kb, times=2)
    with KnowledgeBase.open(empty_kb, options=StoreOptions(retries=3)) as kb:
        report = kb.learn(evidence=[parse_database(text)], inputs={name: text})
        assert (report.step, report.base) == (3, 2)
        assert [(e.kind, e.base) for e in kb.history()] == [
            ("init", None),
            ("undo", 0),
            ("undo", 1),
            ("learn", 2),
        ]
        assert objects_of(text) <= set(kb.knowledge().signature.domain("object").constants)


def test_an_overtaken_step_fails_without_retries_and_writes_nothing(
    empty_kb: Path, zhu2014: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (plan,) = step_texts(zhu2014, 1, 1)
    text = next(iter(plan.values()))
    _overtake(monkeypatch, empty_kb, times=1)
    with KnowledgeBase.open(empty_kb, options=StoreOptions(retries=0)) as kb:
        with pytest.raises(
            StepConflictError,
            match=r"computed on step 0, but step 1 is now the last one .*nothing was written",
        ):
            kb.learn(evidence=[parse_database(text)])
        assert [e.kind for e in kb.history()] == ["init", "undo"]


def test_a_pinned_base_is_never_recomputed(empty_kb: Path, zhu2014: Path) -> None:
    (plan,) = step_texts(zhu2014, 1, 1)
    text = next(iter(plan.values()))
    with KnowledgeBase.open(empty_kb) as kb:
        kb.undo(0)
        with pytest.raises(StepConflictError, match="computed on step 0, but step 1"):
            kb.learn(evidence=[parse_database(text)], base=0)
        with pytest.raises(StepConflictError, match="computed on step 0, but step 1"):
            kb.undo(0, base=0)
        assert kb.learn(evidence=[parse_database(text)], base=1).step == 2
        assert kb.step == 2
