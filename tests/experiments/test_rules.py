"""The rules experiment: OSL from the declarations, the reference, the all-known step."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from mlncla.experiments.api import PRESETS, run_experiment
from mlncla.experiments.common import summarise
from mlncla.experiments.plots import plot_results
from mlncla.experiments.rules import RulesConfig, rules_run
from mlncla.options import OptionError

CONFIG = RulesConfig(
    runs=1, strategies=("naive",), objects=8, batch_size=4, batch_structure_runs=0, templates=False
)


@pytest.fixture(scope="module")
def output() -> dict[str, Any]:
    return rules_run(CONFIG, 0)


def test_a_run_learns_from_the_declarations_and_ends_with_an_all_known_step(
    output: dict[str, Any],
) -> None:
    rows = output["rows"]
    assert [r["step"] for r in rows] == [1, 2, 3]
    # two steps of new objects, then the first step's objects again: nothing unknown, so
    # the paper's rule makes it a structure step
    assert [r["mode"] for r in rows] == ["weights", "weights", "structure"]
    assert rows[0]["clauses"] > 0 and all(r["auc"] > 0.8 for r in rows)
    assert rows[-1]["objects_seen"] == 8


def test_the_figure_is_drawn_from_the_summaries(output: dict[str, Any], tmp_path: Path) -> None:
    rows = output["rows"]
    results = {
        "experiment": "rules",
        "summary": summarise(rows, ["learner", "step"], "auc"),
        "clause_summary": summarise(rows, ["learner", "step"], "clauses"),
    }
    written = plot_results(results, tmp_path)
    assert [p.name for p in written] == ["rules.png", "rules.svg"]
    assert all(p.stat().st_size > 0 for p in written)


def test_the_presets_and_bad_options() -> None:
    assert set(PRESETS["rules"]) == {"paper", "quick", "smoke"}
    with pytest.raises(OptionError, match=r"^the rules experiment sets its learners' training"):
        run_experiment("rules", preset="smoke", training=["joint"], progress=False)
    with pytest.raises(OptionError, match=r"^RulesConfig.max_literals must be an integer"):
        RulesConfig(max_literals=1)
