"""How predicted marginals move over the steps (paper, Fig. 4): changes and crossings.

For a run r, a learner and a pair, p_1 ... p_K are the pair's predicted probabilities
after each of the K steps. Two measures, per run, then summarised over runs:

* the mean absolute change |Δp| = (1 / (K - 1)) Σ_k |p_k - p_{k-1}| (how erratic the
  predictions are), and the change at each step k, |p_k - p_{k-1}|;
* the crossing step: the first step k >= 2 at which p_k is on another side of 0.5 than
  p_1 (sides: below, at, above 0.5), i.e. at which the prediction at threshold 0.5
  flips; none if it never does. Crossing steps compare run by run with a reference
  learner's where both start on the same side (the paper's strategies and ``bayes`` all
  train step 1 alike, each category alone from weight 0, so they share p_1): the same
  step, later (or never, where the reference crosses), earlier (or where the reference
  never does), or neither crosses.

A pair starts *at* 0.5 when nothing the first step taught bears on it: every formula
that could reach it still has weight 0, and exp(0) / (1 + exp(0)) is 0.5 -- or within
the optimiser's residue of it (weights that should be 0 by symmetry are left at about
1e-8, moving p by as much): within ``AT_HALF`` of 0.5 counts as at 0.5.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from itertools import pairwise
from typing import Any

from mlncla.experiments.common import summarise
from mlncla.experiments.paired import paired_differences

__all__ = [
    "AT_HALF",
    "crossing_summary",
    "crossings",
    "marginal_changes",
    "step_changes",
    "volatility",
]

# 100 times the largest residue measured (1.3e-8 on the paper preset), a millionth of the
# probability scale: no decision at threshold 0.5 turns on less.
AT_HALF = 1e-6

Key = tuple[Any, Any, Any]


def _series(pairs: Iterable[Mapping[str, Any]]) -> dict[Key, list[float]]:
    points: dict[Key, list[tuple[int, float]]] = {}
    for row in pairs:
        key = (row["run"], row["learner"], row["pair"])
        points.setdefault(key, []).append((int(row["step"]), float(row["probability"])))
    return {key: [p for _, p in sorted(values)] for key, values in points.items()}


def _side(probability: float) -> str:
    if abs(probability - 0.5) <= AT_HALF:
        return "at"
    return "below" if probability < 0.5 else "above"


def volatility(pairs: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per run, learner and pair: the mean |Δp| from one step to the next."""
    out = []
    for (run, learner, pair), values in _series(pairs).items():
        changes = [abs(b - a) for a, b in pairwise(values)]
        if changes:
            out.append(
                {
                    "run": run,
                    "learner": learner,
                    "pair": pair,
                    "volatility": sum(changes) / len(changes),
                }
            )
    return out


def step_changes(pairs: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per run, learner, pair and step k >= 2: |p_k - p_{k-1}|."""
    return [
        {"run": run, "learner": learner, "pair": pair, "step": k, "change": abs(b - a)}
        for (run, learner, pair), values in _series(pairs).items()
        for k, (a, b) in enumerate(pairwise(values), start=2)
    ]


def crossings(pairs: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per run, learner and pair: p_1, its side of 0.5, and the crossing step (``None``:
    never)."""
    out = []
    for (run, learner, pair), values in _series(pairs).items():
        start = _side(values[0])
        step = next((k for k, p in enumerate(values[1:], start=2) if _side(p) != start), None)
        out.append(
            {
                "run": run,
                "learner": learner,
                "pair": pair,
                "start": values[0],
                "start_side": start,
                "crossing": step,
            }
        )
    return out


def _versus(step: int | None, reference: int | None) -> str:
    if step is None and reference is None:
        return "neither"
    if step == reference:
        return "same"
    if reference is None or (step is not None and step < reference):
        return "earlier"
    return "later"


def crossing_summary(
    rows: Sequence[Mapping[str, Any]], reference: str | None = None
) -> list[dict[str, Any]]:
    """Per learner, pair and start side: runs, runs that cross, the mean crossing step of
    those, and how the crossing compares run by run with the reference learner's
    (default: the first learner) in the runs where it starts on the same side."""
    if not rows:
        return []
    learners = list(dict.fromkeys(row["learner"] for row in rows))
    base = learners[0] if reference is None else reference
    steps = {(r["run"], r["learner"], r["pair"], r["start_side"]): r["crossing"] for r in rows}
    groups: dict[tuple[Any, ...], list[Mapping[str, Any]]] = {}
    for row in rows:
        groups.setdefault((row["learner"], row["pair"], row["start_side"]), []).append(row)
    order = {name: i for i, name in enumerate(learners)}
    pair_order = {name: i for i, name in enumerate(dict.fromkeys(r["pair"] for r in rows))}
    sides = {"above": 0, "at": 1, "below": 2}
    out = []
    for (learner, pair, side), members in sorted(
        groups.items(),
        key=lambda item: (order[item[0][0]], pair_order[item[0][1]], sides[item[0][2]]),
    ):
        crossed = [r["crossing"] for r in members if r["crossing"] is not None]
        versus = [
            _versus(r["crossing"], steps[(r["run"], base, r["pair"], side)])
            for r in members
            if (r["run"], base, r["pair"], side) in steps
        ]
        out.append(
            {
                "learner": learner,
                "pair": pair,
                "start_side": side,
                "runs": len(members),
                "crossed": len(crossed),
                "mean_step": sum(crossed) / len(crossed) if crossed else float("nan"),
                "reference": base,
                **{name: versus.count(name) for name in ("same", "later", "earlier", "neither")},
            }
        )
    return out


def marginal_changes(pairs: Sequence[Mapping[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """Every summary of how the marginals move, as the experiment results store them:
    ``pair_volatility`` (mean |Δp| per learner, over runs x pairs), ``volatility_by_pair``,
    ``volatility_paired`` (per run, minus the first learner's; pair ``all``: the run's mean
    over pairs), ``change_by_step`` (|p_k - p_{k-1}| per learner and step) and
    ``crossing_summary``."""
    runs = volatility(pairs)
    per_run: dict[tuple[Any, Any], list[float]] = {}
    for row in runs:
        per_run.setdefault((row["run"], row["learner"]), []).append(row["volatility"])
    overall = [
        {"run": run, "learner": learner, "pair": "all", "volatility": sum(v) / len(v)}
        for (run, learner), v in per_run.items()
    ]
    return {
        "pair_volatility": summarise(runs, ["learner"], "volatility"),
        "volatility_by_pair": summarise(runs, ["learner", "pair"], "volatility"),
        "volatility_paired": paired_differences([*overall, *runs], ["pair"], "volatility"),
        "change_by_step": summarise(step_changes(pairs), ["learner", "step"], "change"),
        "crossing_summary": crossing_summary(crossings(pairs)),
    }
