"""What the pages show, computed from a knowledge base (the functions the workers run)."""

from __future__ import annotations

import math
from pathlib import Path

from mlncla.knowledge import LearnerConfig
from mlncla.service.dashboard import views
from mlncla.service.dashboard.svg import Series, line_plot
from mlncla.store import KnowledgeBase
from mlncla.syntax import parse_database, parse_mln
from tests.service.dashboard.conftest import STEPS


def test_timeline_marks_undone_steps(eight_steps: Path) -> None:
    with KnowledgeBase.open(eight_steps) as kb:
        entries = views.timeline(kb)
    assert [e.number for e in entries] == list(range(STEPS))
    assert [e.kind for e in entries] == ["init"] + ["learn"] * 6 + ["undo"]
    assert [e.undone_by for e in entries] == [()] * 6 + [(7,), ()]
    assert entries[-1].restores == 5
    assert entries[1].inputs == ("w0s0.db",)
    assert any(line.startswith("5 new object constants") for line in entries[1].brought)
    assert entries[1].changed[0].startswith("weights learning in ")


def test_formula_rows_are_the_knowledge(eight_steps: Path) -> None:
    with KnowledgeBase.open(eight_steps) as kb:
        knowledge = kb.knowledge()
        rows = views.formula_rows(knowledge)
        report = kb.history(5, 1)[0].report
    assert len(rows) == knowledge.triplet_count()
    assert len({r.formula for r in rows}) == len(rows)  # a formula's text is its identity
    # Step 7 restored step 5: its weights are those step 5's report stored.
    after = {f["formula"]: (f["weight_after"], f["count_after"]) for f in report["formulas"]}
    by_text = {r.formula: (r.weight, r.count) for r in rows}
    assert after
    for formula, (weight, count) in after.items():
        assert by_text[formula] == (weight, count)


def test_trajectories_are_every_steps_weights(eight_steps: Path) -> None:
    with KnowledgeBase.open(eight_steps) as kb:
        rows = views.formula_rows(kb.knowledge())
        units = [r.formula for r in rows if "[unit of category" in r.formula]
        chosen = [rows[0].formula, rows[-1].formula, *units, "Nope(x)"]
        found = views.trajectories(kb, chosen)
        naive = views.naive_trajectories(kb, chosen)
    assert found == naive
    assert found.last == STEPS - 1
    assert found.undos == {7: 5}
    assert found.series["Nope(x)"] == [None] * STEPS
    formula = chosen[0]
    assert found.series[formula][7] == found.series[formula][5]  # the undo to step 5
    assert len(set(found.series[formula])) > 2  # it moved


def test_trajectories_of_new_formulas_and_units(tmp_path: Path) -> None:
    """A step with a new predicate and rule: the rule exists from that step on, and the
    category it founds has its unit clause."""
    mln = parse_mln("Shape(object, shape)\nAff(object, action)\nShape(o, +s) => Aff(o, +a)")
    config = LearnerConfig(query=("Aff",), unit_clauses=True)
    with KnowledgeBase.create(tmp_path / "k.kb", mln, config) as kb:
        kb.learn(evidence=[parse_database("Shape(Ball, Round)\nAff(Ball, Throw)")])
        rule = "Colour(object, colour)\nColour(o, +c) => Aff(o, +a)"
        kb.learn(
            parse_mln(rule, signature=kb.knowledge().signature),
            [parse_database("Shape(Cup, Round)\nColour(Cup, Red)\nAff(Cup, Throw)")],
        )
        kb.learn(evidence=[parse_database("Shape(Box, Square)\nAff(Box, Push)")])
        rows = [r.formula for r in views.formula_rows(kb.knowledge())]
        found = views.trajectories(kb, rows)
        naive = views.naive_trajectories(kb, rows)
    assert found == naive
    assert any("[unit of category" in r for r in rows)
    colour = "Colour(o, Red) => Aff(o, Throw)"
    assert colour in rows
    assert found.series[colour][:2] == [None, None]
    assert None not in found.series[colour][2:]


def test_line_plot_breaks_at_missing_values() -> None:
    svg = line_plot([Series("w", (1.0, None, 2.0, 3.0)), Series("hard", (math.inf,) * 4)])
    assert svg.count("<polyline") == 2  # [1.0] and [2.0, 3.0]; the hard formula has none
    assert svg.count("<circle") == 3
