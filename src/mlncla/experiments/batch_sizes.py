"""Study ``batch-sizes``: cumulative learning with steps of 1, 2, 5 or 10 objects, or of a
size drawn at random per step (the paper's open question: does the step size matter?).

Each run shuffles the 40 training objects; for each step size the learners see them in
steps of that size and are evaluated (test ROC AUC, as in the constants experiment)
whenever the objects seen pass a multiple of ``checkpoint`` (and at the end), so every
size is compared at the same numbers of objects seen. A random-size step may pass a
checkpoint by a few objects, or pass several: each checkpoint gets the AUC after the
first step that reaches it (every run has a row for every checkpoint), and each row
keeps the objects actually seen too; a fixed size has a row at the last checkpoint each
of its steps passes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from mlncla.experiments.common import LearnerSettings, dataset, learner_configs, score
from mlncla.knowledge import CumulativeLearner
from mlncla.options import AnyOf, Each, Integer, OneOf, OptionError, validate

__all__ = ["BatchSizesConfig", "batch_sizes_run", "step_sizes"]

RANDOM = "random"


@dataclass(frozen=True, kw_only=True)
class BatchSizesConfig(LearnerSettings):
    """The ``batch-sizes`` study's settings (see the module): ``runs`` orders of the training
    objects; the step ``sizes`` compared (``"random"``: a size drawn per step, uniformly from
    ``random_range``); learners scored whenever the objects seen pass a multiple of
    ``checkpoint``."""

    runs: int = 5
    sizes: tuple[int | str, ...] = (1, 2, 5, 10, RANDOM)
    random_range: tuple[int, int] = (1, 10)  # sizes drawn uniformly from this range
    checkpoint: int = 5
    strategies: tuple[str, ...] = ("naive", "conservative", "balanced", "bayes", "laplace")

    def __post_init__(self) -> None:
        super().__post_init__()
        validate(
            self,
            runs=Integer(low=1),
            sizes=Each(AnyOf(Integer(low=1), OneOf(RANDOM)), nonempty=True),
            random_range=Each(Integer(low=1), nonempty=True),
            checkpoint=Integer(low=1),
        )
        low, high = self.random_range
        if len(self.random_range) != 2 or low > high:
            raise OptionError(
                f"BatchSizesConfig.random_range must be (low, high) with low <= high, "
                f"got {self.random_range!r}"
            )


def step_sizes(
    size: int | str, total: int, rng: np.random.Generator, bounds: tuple[int, int]
) -> list[int]:
    """The sizes of the steps that feed ``total`` objects (the last one may be smaller)."""
    sizes = []
    left = total
    while left > 0:
        step = int(rng.integers(bounds[0], bounds[1] + 1)) if size == RANDOM else int(size)
        sizes.append(min(step, left))
        left -= sizes[-1]
    return sizes


def _checkpoints(before: int, seen: int, every: int, total: int) -> list[int]:
    """The checkpoints a step from ``before`` to ``seen`` objects passes: the multiples of
    ``every`` in (before, seen], and ``total`` once reached."""
    passed = list(range((before // every + 1) * every, seen + 1, every))
    if seen == total and total not in passed:
        passed.append(total)
    return passed


def batch_sizes_run(config: BatchSizesConfig, run: int) -> dict[str, Any]:
    """One run: a shuffled order of the training objects, every step size and learner on it;
    ``rows`` holds one test AUC per (size, learner, checkpoint)."""
    data = dataset(config.affordances)
    rng = np.random.default_rng([config.seed, run])
    order = [str(o) for o in rng.permutation(np.array(data.train_objects, dtype=object))]
    truth = data.true_atoms()
    rows: list[dict[str, Any]] = []
    for size in config.sizes:
        sizes = step_sizes(
            size, len(order), np.random.default_rng([config.seed, run, 1]), config.random_range
        )
        for label, learner_config in learner_configs(config, data.query):
            learner = CumulativeLearner.from_mln(data.mln, learner_config)
            seen = 0
            for step, count in enumerate(sizes, start=1):
                before = seen
                learner.learn(evidence=data.training(order[seen : seen + count]))
                seen += count
                passed = _checkpoints(before, seen, config.checkpoint, len(order))
                if size != RANDOM:  # a fixed size is shown where it is: at the last one
                    passed = passed[-1:]
                if not passed:
                    continue
                auc = score(learner.query(data.test), truth, config.metric)
                for checkpoint in passed:
                    rows.append(
                        {
                            "run": run,
                            "batch": str(size),
                            "learner": label,
                            "step": step,
                            "objects_seen": seen,
                            "checkpoint": checkpoint,
                            "auc": auc,
                        }
                    )
    return {"run": run, "order": order, "rows": rows}
