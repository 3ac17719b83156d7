"""Pieces shared by the experiments: the dataset per worker, scoring, summaries."""

from __future__ import annotations

import math
import platform
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from functools import lru_cache
from typing import Any, TypeVar

import numpy as np
from scipy import stats

from mlncla.datasets import ObjectDataset, load_zhu2014
from mlncla.experiments.metrics import mean_group_auc, roc_auc
from mlncla.inference import InferenceResult
from mlncla.knowledge import COUNT_MODES, PRIOR_MEANS, STRATEGIES, TRAINING_MODES, LearnerConfig
from mlncla.knowledge.strategies import training_of
from mlncla.options import Each, Flag, Integer, OneOf, validate
from mlncla.version import __version__

__all__ = [
    "METRICS",
    "LearnerSettings",
    "dataset",
    "learner_configs",
    "learner_label",
    "mean_interval",
    "run_header",
    "score",
    "summarise",
    "timed",
]

# pooled: one ROC AUC over every test (object, affordance) pair (the paper's);
# mauc: the mean of one AUC per affordance (Zhu et al. 2014's mAUC).
METRICS = ("pooled", "mauc")

T = TypeVar("T")


@lru_cache(maxsize=4)
def dataset(affordances: int = 15) -> ObjectDataset:
    """The affordance data, loaded once per process (experiment workers reuse it)."""
    return load_zhu2014(affordances)


def score(result: InferenceResult, truth: frozenset[str], metric: str = "pooled") -> float:
    """ROC AUC of the result's probabilities against the true atoms (NaN if undefined):
    ``pooled`` over all atoms, or ``mauc``, the mean over the atoms' last argument (the
    affordance) of each one's AUC."""
    names = result.names()
    labels = [n in truth for n in names]
    if all(labels) or not any(labels):
        return float("nan")
    if metric == "mauc":
        groups = [n[n.rindex(",") + 1 : -1] if "," in n else "" for n in names]
        return mean_group_auc(labels, result.probabilities, groups)
    return roc_auc(labels, result.probabilities)


@dataclass(frozen=True, kw_only=True)
class LearnerSettings:
    """What every experiment config shares: the cumulative learners it runs and how it
    scores them. ``training``: the modes each strategy runs in (``"default"``: its own;
    see :class:`~mlncla.knowledge.LearnerConfig`); ``zero_prior_strategies`` also run
    with the prior centred on 0 (a labelled comparison row)."""

    strategies: tuple[str, ...] = ("naive", "conservative", "balanced", "bayes")
    training: tuple[str, ...] = ("default",)
    affordances: int = 15
    count_mode: str = "predicate"  # evidence counts z: the paper's, or "literal"
    prior_mean: str = "stored"  # the training prior's centre: as Alchemy, or "zero"
    unit_clauses: bool = False
    zero_prior_strategies: tuple[str, ...] = ()
    metric: str = "pooled"
    seed: int = 0

    def __post_init__(self) -> None:
        strategy = OneOf(*STRATEGIES.names())
        validate(
            self,
            strategies=Each(strategy, nonempty=True),
            training=Each(OneOf("default", *TRAINING_MODES), nonempty=True),
            affordances=OneOf(14, 15),
            count_mode=OneOf(*COUNT_MODES),
            prior_mean=OneOf(*PRIOR_MEANS),
            unit_clauses=Flag(),
            zero_prior_strategies=Each(strategy),
            metric=OneOf(*METRICS),
            seed=Integer(),
        )


def run_header(
    name: str,
    preset: str,
    config: LearnerSettings,
    seed: int,
    jobs: int,
    scheduler: object,
    outputs: Sequence[Mapping[str, Any]],
    rows: list[dict[str, Any]],
) -> dict[str, Any]:
    """What every experiment's results.json starts with: what was run, on what, by whom."""
    data = dataset(config.affordances)
    return {
        "experiment": name,
        "preset": preset,
        "config": asdict(config),
        "seed": seed,
        "mlncla": __version__,
        "python": platform.python_version(),
        "dataset": data.name + " (reconstruction of Zhu et al. 2014; see its README)",
        "objects": len(data.train_objects),
        "jobs": jobs,
        "scheduler": None if scheduler is None else str(scheduler),
        "orders": [output["order"] for output in outputs],
        "runs": rows,
    }


def learner_label(strategy: str, training: str = "default") -> str:
    """``CL-<strategy>``, with ``-<mode>`` when the training mode is not the strategy's own."""
    if training in ("default", training_of(STRATEGIES.get(strategy))):
        return f"CL-{strategy}"
    return f"CL-{strategy}-{training}"


def learner_configs(config: Any, query: str) -> list[tuple[str, LearnerConfig]]:
    """The cumulative learners an experiment runs: one per strategy and training mode,
    labelled ``CL-<strategy>`` (its own mode) or ``CL-<strategy>-<mode>``, then the
    zero-prior comparisons, labelled ``CL-<strategy>-mean0``."""
    chosen: dict[str, tuple[str, str, str]] = {}
    for strategy in config.strategies:
        for mode in config.training:
            own = training_of(STRATEGIES.get(strategy))
            if own == "online" and mode not in ("default", own):
                # online is its training mode: trained otherwise (no prior, the trained
                # weight kept) it is naive in that mode, the same learner twice
                continue
            label = learner_label(strategy, mode)
            chosen.setdefault(label, (strategy, config.prior_mean, mode))
    for strategy in config.zero_prior_strategies:
        chosen.setdefault(f"CL-{strategy}-mean0", (strategy, "zero", "default"))
    return [
        (
            label,
            LearnerConfig(
                strategy=strategy,
                query=(query,),
                count_mode=config.count_mode,
                prior_mean=prior_mean,
                unit_clauses=config.unit_clauses,
                training=None if mode == "default" else mode,
            ),
        )
        for label, (strategy, prior_mean, mode) in chosen.items()
    ]


def timed(function: Callable[[], T]) -> tuple[T, float]:
    """``function()``'s value and the wall-clock seconds it took."""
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
