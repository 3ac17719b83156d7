"""How marginals move: crossings of 0.5, |Δp|, paired differences (small hand-made runs)."""

from __future__ import annotations

import math
from typing import Any

import pytest

from mlncla.experiments.paired import paired_differences
from mlncla.experiments.trajectories import (
    crossing_summary,
    crossings,
    marginal_changes,
    step_changes,
    volatility,
)

# run -> learner -> probabilities of one pair over 4 steps
SERIES = {
    0: {"A": [0.5, 0.5, 0.2, 0.1], "B": [0.5, 0.5, 0.4, 0.3], "C": [0.5, 0.5, 0.5, 0.5]},
    1: {"A": [0.7, 0.4, 0.3, 0.3], "B": [0.7, 0.6, 0.45, 0.4], "C": [0.7, 0.6, 0.6, 0.6]},
    2: {"A": [0.3, 0.3, 0.3, 0.3], "B": [0.3, 0.6, 0.3, 0.3], "C": [0.3, 0.3, 0.3, 0.3]},
}


def _pairs() -> list[dict[str, Any]]:
    return [
        {"run": run, "learner": learner, "step": k, "pair": "X-Y", "probability": p}
        for run, learners in SERIES.items()
        for learner, values in learners.items()
        for k, p in enumerate(values, start=1)
    ]


def test_crossing_is_the_first_step_on_another_side_of_one_half() -> None:
    rows = crossings(_pairs())
    found = {(r["run"], r["learner"]): (r["start_side"], r["crossing"]) for r in rows}
    assert found[(0, "A")] == ("at", 3) and found[(0, "B")] == ("at", 3)
    assert found[(0, "C")] == ("at", None)  # never leaves 0.5
    assert found[(1, "A")] == ("above", 2) and found[(1, "B")] == ("above", 3)
    assert found[(1, "C")] == ("above", None)
    assert found[(2, "B")] == ("below", 2)  # crossing up and back counts at the first step
    residue = [
        {"run": 0, "learner": "A", "step": k, "pair": "X-Y", "probability": p}
        for k, p in enumerate([0.5 + 1e-8, 0.5 - 1e-8, 0.5 + 2e-6], start=1)
    ]
    (only,) = crossings(residue)
    assert (only["start_side"], only["crossing"]) == ("at", 3)  # the optimiser's residue is 0.5


def test_crossing_summary_compares_run_by_run_with_the_first_learner() -> None:
    rows = {(r["learner"], r["start_side"]): r for r in crossing_summary(crossings(_pairs()))}
    b_at, c_at, b_above = rows[("B", "at")], rows[("C", "at")], rows[("B", "above")]
    assert (b_at["runs"], b_at["crossed"], b_at["mean_step"], b_at["same"]) == (1, 1, 3.0, 1)
    assert (c_at["crossed"], c_at["later"]) == (0, 1)  # never, where A crosses: later
    assert math.isnan(c_at["mean_step"])
    assert (b_above["later"], b_above["same"], b_above["earlier"]) == (1, 0, 0)
    b_below = rows[("B", "below")]
    assert (b_below["earlier"], b_below["neither"]) == (1, 0)  # A never crosses in run 2
    assert rows[("C", "below")]["neither"] == 1
    assert {r["reference"] for r in rows.values()} == {"A"}


def test_volatility_and_step_changes_are_mean_and_single_absolute_changes() -> None:
    by_key = {(r["run"], r["learner"]): r["volatility"] for r in volatility(_pairs())}
    assert by_key[(0, "A")] == pytest.approx((0.0 + 0.3 + 0.1) / 3)
    assert by_key[(2, "B")] == pytest.approx((0.3 + 0.3 + 0.0) / 3)
    changes = {(r["run"], r["learner"], r["step"]): r["change"] for r in step_changes(_pairs())}
    assert changes[(1, "A", 2)] == pytest.approx(0.3)
    assert min(k for _, _, k in changes) == 2 and len(changes) == 3 * 3 * 3
    tables = marginal_changes(_pairs())
    paired = {r["learner"]: r for r in tables["volatility_paired"] if r["pair"] == "all"}
    expected = [by_key[(run, "C")] - by_key[(run, "A")] for run in SERIES]
    assert paired["C"]["mean"] == pytest.approx(sum(expected) / 3)
    assert (paired["C"]["lower"], paired["C"]["equal"]) == (2, 1)
    assert {r["learner"] for r in tables["pair_volatility"]} == {"A", "B", "C"}


def test_paired_differences_use_only_shared_runs() -> None:
    rows = [
        {"run": 0, "learner": "A", "step": 1, "auc": 0.5},
        {"run": 1, "learner": "A", "step": 1, "auc": 0.6},
        {"run": 0, "learner": "B", "step": 1, "auc": 0.8},
        {"run": 2, "learner": "B", "step": 1, "auc": 0.9},  # A has no run 2
        {"run": 1, "learner": "B", "step": 1, "auc": float("nan")},
    ]
    (only,) = paired_differences(rows, ["step"], "auc")
    assert (only["learner"], only["reference"], only["n"]) == ("B", "A", 1)
    assert only["mean"] == pytest.approx(0.3) and only["low"] == only["high"] == only["mean"]
    assert paired_differences(rows, ["step"], "auc", reference="B")[0]["mean"] == pytest.approx(
        -0.3
    )
    assert paired_differences([], ["step"], "auc") == []
