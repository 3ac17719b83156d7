"""The knowledge-base API: the same learn / query / explain as the in-memory learner,
the typed StepReport, rule text over known predicates, undo, history and export."""

from __future__ import annotations

import inspect
from pathlib import Path

import pytest

from mlncla.errors import UndeclaredPredicateError
from mlncla.knowledge import CumulativeLearner, FormulaChange, LearnerConfig, StepReport
from mlncla.options import OptionError
from mlncla.store import HistoryEntry, KnowledgeBase
from mlncla.syntax import load_mln, parse_database, parse_mln
from tests.store.steps import CONFIG, step_texts

MODEL = (
    "HasShape(object, shape)\nHasMaterial(object, material)\nHasAffordance(object, action)\n"
    "HasShape(o, +s) => HasAffordance(o, +a)\n"
)
STEP = ["HasShape(Mug, Cylinder)", "HasMaterial(Mug, Glass)", "HasAffordance(Mug, Pour)"]
RULE = "HasMaterial(o, +m) => HasAffordance(o, +a)"
SCENE = ["HasShape(Jug, Cylinder)", "HasMaterial(Jug, Glass)"]
CONFIG_SMALL = LearnerConfig(query=("HasAffordance",))


def _kb(tmp_path: Path) -> KnowledgeBase:
    return KnowledgeBase.create(tmp_path / "robot.kb", MODEL, CONFIG_SMALL)


def test_the_kb_learns_as_the_learner_does(tmp_path: Path) -> None:
    learner = CumulativeLearner.from_mln(parse_mln(MODEL), CONFIG_SMALL)
    with _kb(tmp_path) as kb:
        for step in (dict(evidence=STEP), dict(formulas=RULE, evidence=STEP)):
            in_memory = learner.learn(**step)  # type: ignore[arg-type]
            stored = kb.learn(**step)  # type: ignore[arg-type]
            assert isinstance(stored, StepReport) and stored.step == kb.step
            assert stored.base == stored.step - 1
            same = ("mode", "known", "unknown", "categories_touched", "formulas")
            assert [getattr(stored, n) for n in same] == [getattr(in_memory, n) for n in same]
        assert kb.query(SCENE).marginals() == learner.query(SCENE).marginals()
        assert kb.explain(SCENE, "HasAffordance(Jug, Pour)").format() == (
            learner.explain(SCENE, "HasAffordance(Jug,Pour)").format()
        )
        assert kb.learner().knowledge is kb.learner().knowledge  # kept between queries


def test_a_rule_over_known_predicates_needs_no_declaration(tmp_path: Path) -> None:
    with _kb(tmp_path) as kb:
        report = kb.learn(formulas=RULE)
        assert report.mode == "none" and report.categories_created == (2,)
        assert report.inputs == {"<formulas>": report.inputs["<formulas>"]}
        assert len(report.inputs["<formulas>"]) == 64
        with pytest.raises(UndeclaredPredicateError, match=r"<formulas>:1:1: .*'HasColour'"):
            kb.learn(formulas="HasColour(o, +c) => HasAffordance(o, +a)")
        with pytest.raises(OptionError, match="mln= or formulas=, not both"):
            kb.learn(mln=parse_mln(MODEL), formulas=RULE)
        with pytest.raises(OptionError, match=r"formulas must be \.mln text"):
            kb.learn(formulas=parse_mln(MODEL))  # type: ignore[arg-type]
        assert kb.step == 1  # the refused steps wrote nothing


def test_undo_history_and_export(tmp_path: Path) -> None:
    with _kb(tmp_path) as kb:
        first = kb.learn(evidence=STEP, inputs={"step.db": "\n".join(STEP)})
        before = kb.query(SCENE).probability("HasAffordance(Jug, Pour)")
        kb.learn(formulas=RULE, evidence=parse_database("\n".join(STEP)))
        assert kb.query(SCENE).probability("HasAffordance(Jug, Pour)") != before
        assert kb.query(SCENE, step=1).probability("HasAffordance(Jug,Pour)") == before
        assert kb.undo(1) == 3
        assert kb.query(SCENE).probability("HasAffordance(Jug,Pour)") == before
        history = kb.history()
        assert [e.kind for e in history] == ["init", "learn", "learn", "undo"]
        assert history[1].step_report == first
        assert history[0].step_report is None and history[3].describe() == (
            "back to the state after step 1"
        )
        assert history[1].describe() == first.summary()
        text = kb.export(tmp_path / "out.mln")
        assert (tmp_path / "out.mln").read_text() == text and "HasShape(o, Cylinder)" in text
        assert kb.export(format="json", step=0).startswith("{")
        with pytest.raises(OptionError, match="format must be one of 'mln', 'json', got 'xml'"):
            kb.export(format="xml")


def test_create_refuses_a_config_of_another_kind(tmp_path: Path) -> None:
    with pytest.raises(OptionError, match="config must be a LearnerConfig, got dict"):
        KnowledgeBase.create(tmp_path / "robot.kb", MODEL, {"query": ["HasAffordance"]})  # type: ignore[arg-type]
    assert not (tmp_path / "robot.kb").exists()


def test_a_step_report_repr_is_short(tmp_path: Path, zhu2014: Path) -> None:
    (plan,) = step_texts(zhu2014, 1, 1)
    (text,) = plan.values()
    with KnowledgeBase.create(
        tmp_path / "zhu.kb", load_mln(zhu2014 / "affordance.mln"), CONFIG
    ) as kb:
        report = kb.learn(evidence=parse_database(text))
    assert len(report.formulas) > 1000  # (the full repr of such a report was 330,000 chars)
    assert len(repr(report)) <= 300
    assert repr(report).startswith("StepReport(step 1 on 0: weights learning, categories")
    assert StepReport.from_json(report.to_json()) == report


@pytest.mark.parametrize(
    "owner", [KnowledgeBase, CumulativeLearner, StepReport, FormulaChange, HistoryEntry]
)
def test_every_public_name_has_a_docstring(owner: type) -> None:
    assert (owner.__doc__ or "").strip()
    missing = [
        name
        for name, member in inspect.getmembers(owner)
        if not name.startswith("_")
        and (inspect.isfunction(member) or inspect.ismethod(member) or isinstance(member, property))
        and not ((member.fget if isinstance(member, property) else member).__doc__ or "").strip()
    ]
    assert missing == []
