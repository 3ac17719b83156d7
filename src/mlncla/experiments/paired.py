"""Paired differences: every learner against the first one, over the runs they share.

The learners of an experiment run on the same orders (run ``r`` shuffles the same way for
all of them), so a difference between two of them is measured per run,
d_r = x_r(learner) - x_r(reference), and summarised by its mean and the Student-t 95 %
interval of that mean. It is much tighter than two unpaired intervals side by side, and
says what they cannot: whether one learner is above the other run by run.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from mlncla.experiments.common import mean_interval

__all__ = ["paired_differences"]


def paired_differences(
    rows: Iterable[Mapping[str, Any]],
    keys: Sequence[str],
    value: str,
    reference: str | None = None,
) -> list[dict[str, Any]]:
    """Per learner other than ``reference`` (default: the first learner of ``rows``) and
    per combination of ``keys``: the mean and 95 % interval of ``value`` minus the
    reference's over the runs both have, and in how many runs it is higher, equal, lower.

    >>> rows = [{"run": r, "learner": n, "step": 1, "auc": a}
    ...         for r, (x, y) in enumerate([(0.5, 0.7), (0.6, 0.7), (0.7, 0.7)])
    ...         for n, a in (("A", x), ("B", y))]
    >>> [(d["learner"], round(d["mean"], 3), d["higher"], d["equal"], d["lower"])
    ...  for d in paired_differences(rows, ["step"], "auc")]
    [('B', 0.1, 2, 1, 0)]
    """
    values: dict[tuple[str, tuple[Any, ...], Any], float] = {}
    learners: list[str] = []
    for row in rows:
        if row["learner"] not in learners:
            learners.append(row["learner"])
        values[(row["learner"], tuple(row[k] for k in keys), row["run"])] = float(row[value])
    if not learners:
        return []
    base = learners[0] if reference is None else reference
    out = []
    for learner in learners:
        if learner == base:
            continue
        groups: dict[tuple[Any, ...], list[float]] = {}
        for (name, group, run), x in values.items():
            other = values.get((base, group, run))
            if name == learner and other is not None and x == x and other == other:
                groups.setdefault(group, []).append(x - other)
        for group, differences in groups.items():
            mean, low, high, n = mean_interval(differences)
            out.append(
                {
                    "learner": learner,
                    "reference": base,
                    **dict(zip(keys, group, strict=True)),
                    "mean": mean,
                    "low": low,
                    "high": high,
                    "n": n,
                    "higher": sum(d > 0 for d in differences),
                    "equal": sum(d == 0 for d in differences),
                    "lower": sum(d < 0 for d in differences),
                }
            )
    return out
