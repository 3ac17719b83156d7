"""Pieces shared by the experiments: the dataset per worker, scoring, summaries."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from functools import lru_cache
from typing import Any, TypeVar

import numpy as np
from scipy import stats

from mlncla.datasets import ObjectDataset, load_zhu2014
from mlncla.experiments.metrics import roc_auc
from mlncla.inference import InferenceResult

__all__ = ["dataset", "mean_interval", "score", "summarise", "timed"]

T = TypeVar("T")


@lru_cache(maxsize=4)
def dataset(affordances: int = 15) -> ObjectDataset:
    """The affordance data, loaded once per process (experiment workers reuse it)."""
    return load_zhu2014(affordances)


def score(result: InferenceResult, truth: frozenset[str]) -> float:
    """ROC AUC of the result's probabilities against the true atoms (NaN if undefined)."""
    names = result.names()
    labels = [n in truth for n in names]
    if all(labels) or not any(labels):
        return float("nan")
    return roc_auc(labels, result.probabilities)


def timed(function: Callable[[], T]) -> tuple[T, float]:
    start = time.perf_counter()
    value = function()
    return value, time.perf_counter() - start


def mean_interval(values: Sequence[float], level: float = 0.95) -> tuple[float, float, float, int]:
    """Mean and the Student-t confidence interval of the mean; NaNs are left out."""
    x = np.asarray([v for v in values if not math.isnan(v)], dtype=np.float64)
    n = len(x)
    if n == 0:
        return float("nan"), float("nan"), float("nan"), 0
    mean = float(x.mean())
    if n == 1:
        return mean, mean, mean, 1
    half = float(stats.t.ppf(0.5 + level / 2, n - 1) * x.std(ddof=1) / math.sqrt(n))
    return mean, mean - half, mean + half, n


def summarise(
    rows: Iterable[Mapping[str, Any]], keys: Sequence[str], value: str
) -> list[dict[str, Any]]:
    """Mean and 95 % interval of ``value`` per combination of ``keys``."""
    groups: dict[tuple[Any, ...], list[float]] = {}
    for row in rows:
        groups.setdefault(tuple(row[k] for k in keys), []).append(float(row[value]))
    out = []
    for group, values in groups.items():
        mean, low, high, n = mean_interval(values)
        out.append(
            {**dict(zip(keys, group, strict=True)), "mean": mean, "low": low, "high": high, "n": n}
        )
    return out
