"""The "learning new constants" experiment (paper, Fig. 3a) and the marginals (Fig. 4).

Each run shuffles the training objects, feeds them to the cumulative learner in steps of
``batch_size`` (8 steps of 5 for the 40 objects), and after every step queries the query
predicate for all test objects given all test evidence: ROC AUC over every test (object,
affordance) pair, and the probability of a few chosen pairs. Baselines: batch learning
(discriminative and generative) on all training objects, and -- to show what incremental
learning saves -- batch learning retrained on the objects seen so far at each step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from mlncla.experiments.common import (
    LearnerSettings,
    dataset,
    learner_configs,
    score,
    timed,
)
from mlncla.inference import infer
from mlncla.knowledge import CumulativeLearner
from mlncla.learning import learn_weights
from mlncla.options import Integer, validate

__all__ = ["DEFAULT_PAIRS", "ConstantsConfig", "batch_baselines", "constants_run"]

# Nine test (object, affordance) pairs for Fig. 4, Camel-Grasp among them.
DEFAULT_PAIRS: tuple[tuple[str, str], ...] = (
    ("Camel", "Grasp"),
    ("Camel", "Ride"),
    ("Banjo", "Play"),
    ("Pencil", "WriteWith"),
    ("Kayak", "Row"),
    ("Bowl", "PourFrom"),
    ("Monitor", "Watch"),
    ("Bench", "SitOn"),
    ("Hammer", "Lift"),
)
STRATEGIES = ("naive", "conservative", "balanced", "bayes", "laplace", "online")


@dataclass(frozen=True, kw_only=True)
class ConstantsConfig(LearnerSettings):
    """The constants experiment's settings (see the module): ``runs`` orders of the training objects
    fed in steps of ``batch_size``; the first ``seen_baseline_runs`` runs also retrain batch
    learners on the objects seen at each step; ``pairs``: the (object, affordance) pairs whose
    marginals are recorded."""

    runs: int = 20
    batch_size: int = 5
    strategies: tuple[str, ...] = STRATEGIES
    seen_baseline_runs: int = 20  # runs that also retrain batch learners on what was seen
    pairs: tuple[tuple[str, str], ...] = DEFAULT_PAIRS

    def __post_init__(self) -> None:
        super().__post_init__()
        validate(
            self,
            runs=Integer(low=1),
            batch_size=Integer(low=1),
            seen_baseline_runs=Integer(low=0),
        )


def _batch(
    method: str, objects: list[str], affordances: int, metric: str = "pooled"
) -> tuple[float, float]:
    data = dataset(affordances)
    query = [data.query] if method == "discriminative" else []
    learned, seconds = timed(
        lambda: learn_weights(
            data.mln,
            [data.training(objects)],
            method=method,
            query=query,
            add_units=method == "generative",
        )
    )
    result = infer(learned.mln, [data.test], query=[data.query])
    return score(result, data.true_atoms(), metric), seconds


def batch_baselines(affordances: int = 15, metric: str = "pooled") -> dict[str, dict[str, float]]:
    """Discriminative and generative batch learning on all training objects."""
    data = dataset(affordances)
    out = {}
    for method in ("discriminative", "generative"):
        auc, seconds = _batch(method, list(data.train_objects), affordances, metric)
        out[method] = {"auc": auc, "learn_time": seconds}
    return out


def constants_run(config: ConstantsConfig, run: int) -> dict[str, Any]:
    """One run: a shuffled order of the training objects, every strategy on it."""
    data = dataset(config.affordances)
    rng = np.random.default_rng([config.seed, run])
    order = [str(o) for o in rng.permutation(np.array(data.train_objects, dtype=object))]
    steps = [order[i : i + config.batch_size] for i in range(0, len(order), config.batch_size)]
    truth = data.true_atoms()
    pair_names = [f"{data.query}({o},{a})" for o, a in config.pairs]
    rows: list[dict[str, Any]] = []
    pairs: list[dict[str, Any]] = []
    for label, learner_config in learner_configs(config, data.query):
        learner = CumulativeLearner.from_mln(data.mln, learner_config)
        for k, objects in enumerate(steps, start=1):
            _, learn_time = timed(lambda: learner.learn(evidence=data.training(objects)))  # noqa: B023
            result = learner.query(data.test)
            marginals = result.marginals()
            rows.append(
                {
                    "run": run,
                    "learner": label,
                    "step": k,
                    "objects_seen": min(k * config.batch_size, len(order)),
                    "auc": score(result, truth, config.metric),
                    "learn_time": learn_time,
                }
            )
            for (obj, affordance), name in zip(config.pairs, pair_names, strict=True):
                pairs.append(
                    {
                        "run": run,
                        "learner": label,
                        "step": k,
                        "pair": f"{obj}-{affordance}",
                        "probability": marginals.get(name, float("nan")),
                    }
                )
    if run < config.seen_baseline_runs:
        for k in range(1, len(steps) + 1):
            seen = order[: k * config.batch_size]
            for method in ("discriminative", "generative"):
                auc, seconds = _batch(method, seen, config.affordances, config.metric)
                rows.append(
                    {
                        "run": run,
                        "learner": f"batch-{method}-seen",
                        "step": k,
                        "objects_seen": len(seen),
                        "auc": auc,
                        "learn_time": seconds,
                    }
                )
    return {"run": run, "order": order, "rows": rows, "pairs": pairs}
