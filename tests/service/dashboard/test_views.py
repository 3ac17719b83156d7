"""What the pages show, computed from a knowledge base (the functions the workers run)."""

from __future__ import annotations

import math
from pathlib import Path

from mlncla.service.dashboard import views
from mlncla.service.dashboard.svg import Series, line_plot
from mlncla.store import KnowledgeBase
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


def test_trajectories_follow_the_reports(eight_steps: Path) -> None:
    formula = "IsA(o, Animal) => HasAffordance(o, Grasp)"
    with KnowledgeBase.open(eight_steps) as kb:
        found = views.trajectories(kb, [formula, "Nope(x)"])
        history = kb.history()
    series = found.series
    assert found.last == STEPS - 1
    assert found.undos == {7: 5}
    expected: list[float | None] = [0.0]  # the model's weight
    for entry in history[1:]:
        if entry.kind == "undo":
            expected.append(expected[entry.report["to"]])
        else:
            (row,) = [f for f in entry.report["formulas"] if f["formula"] == formula]
            expected.append(row["weight_after"])
    assert series[formula] == expected
    assert series["Nope(x)"] == [None] * STEPS


def test_line_plot_breaks_at_missing_values() -> None:
    svg = line_plot([Series("w", (1.0, None, 2.0, 3.0)), Series("hard", (math.inf,) * 4)])
    assert svg.count("<polyline") == 2  # [1.0] and [2.0, 3.0]; the hard formula has none
    assert svg.count("<circle") == 3
