"""Study ``scale``: the cost of one cumulative step against batch retraining, from 40 to
20,000 objects seen.

Synthetic objects are resampled from the training objects with their vocabularies: a
random training object's category atoms are copied; each of its visual attributes is
kept with probability 0.8 and each other one added with 0.03; its weight and size bins
are kept with 0.8 (else another bin, uniformly); each of its affordances is kept with
0.95 and each other one added with 0.02. The learner sees the objects as a stream of
steps of ``step_objects`` new objects (4,000 steps to 20,000 objects): every size of
``sizes`` is reached by such steps only, so what a size reports -- the median wall and
CPU time of the steps since the previous size (the CPU time does not count other
processes on a shared machine), and the test AUC after them -- comes from the same
steps. The last step reaching each size is traced for its peak memory (``tracemalloc``:
Python and numpy allocations; tracing slows it down, so it is left out of the times).
Batch discriminative learning on every object seen (the same objects) is timed and
traced the same way (once each); both are scored on the 22 test objects.
"""

from __future__ import annotations

import time
import tracemalloc
from collections.abc import Callable
from dataclasses import dataclass
from itertools import pairwise
from typing import Any, TypeVar

import numpy as np

from mlncla.datasets import ObjectDataset
from mlncla.experiments.common import LearnerSettings, dataset, learner_configs, score
from mlncla.inference import infer
from mlncla.knowledge import CumulativeLearner
from mlncla.learning import learn_weights
from mlncla.model.evidence import Database, GroundLiteral
from mlncla.options import Each, Flag, Integer, OptionError, validate

__all__ = ["ScaleConfig", "resample_objects", "scale_run"]

T = TypeVar("T")

# predicate -> how its atoms are resampled: ("set", keep, add) for a set of values per
# object, ("one", keep) for one value per object
RESAMPLING: dict[str, tuple[str, float, float]] = {
    "HasVisualAttribute": ("set", 0.8, 0.03),
    "HasAffordance": ("set", 0.95, 0.02),
    "HasWeight": ("one", 0.8, 0.0),
    "HasSize": ("one", 0.8, 0.0),
}


@dataclass(frozen=True, kw_only=True)
class ScaleConfig(LearnerSettings):
    """``sizes``: the objects seen at each measurement, each a multiple of
    ``step_objects`` and at least two steps after the previous one (one traced for its
    memory, the others timed)."""

    runs: int = 1
    sizes: tuple[int, ...] = (40, 200, 1000, 5000, 20000)
    step_objects: int = 5
    batch: bool = True  # also time batch retraining on every object seen
    strategies: tuple[str, ...] = ("laplace",)

    def __post_init__(self) -> None:
        super().__post_init__()
        validate(
            self,
            runs=Integer(low=1),
            sizes=Each(Integer(low=1), nonempty=True),
            step_objects=Integer(low=1),
            batch=Flag(),
        )
        if any(b <= a for a, b in pairwise(self.sizes)):
            raise OptionError(
                f"ScaleConfig.sizes must be increasing, got {self.sizes!r}",
                hint="objects seen at each measurement, smallest first",
            )
        step = self.step_objects
        if any(size % step for size in self.sizes) or any(
            b - a < 2 * step for a, b in pairwise((0, *self.sizes))
        ):
            raise OptionError(
                f"ScaleConfig.sizes must be multiples of step_objects ({step}), each at "
                f"least {2 * step} objects after the previous one, got {self.sizes!r}",
                hint="every size is reached by whole steps: one traced, the others timed",
            )


def resample_objects(
    data: ObjectDataset, count: int, *, seed: int = 0, prefix: str = "R"
) -> list[Database]:
    """``count`` synthetic objects ``R1``, ``R2``, ... resampled from the training objects
    (module docstring), one database each.

    >>> from mlncla.experiments.common import dataset
    >>> [db.literals[0].args[0] for db in resample_objects(dataset(), 2, seed=1)]
    ['R1', 'R2']
    """
    rng = np.random.default_rng(seed)
    names = data.train_objects
    signature = data.mln.signature
    out = []
    for k, pick in enumerate(rng.integers(len(names), size=count), start=1):
        name = f"{prefix}{k}"
        source = data.train[names[pick]].literals
        literals = [
            GroundLiteral(lit.predicate, (name, *lit.args[1:]), lit.truth)
            for lit in source
            if lit.predicate not in RESAMPLING
        ]
        for predicate, (kind, keep, add) in RESAMPLING.items():
            if not signature.has_predicate(predicate):
                continue
            values = signature.domain(signature.predicate(predicate).domains[1]).constants
            had = [lit.args[1] for lit in source if lit.predicate == predicate and lit.truth == 1]
            if kind == "set":
                chosen = [v for v in values if rng.random() < (keep if v in had else add)]
            else:
                chosen = []
                for value in had:
                    others = [v for v in values if v != value]
                    kept = rng.random() < keep or not others
                    chosen.append(value if kept else others[rng.integers(len(others))])
            literals += [GroundLiteral(predicate, (name, value)) for value in chosen]
        out.append(Database(tuple(literals)))
    return out


def _timed(function: Callable[[], T]) -> tuple[T, float, float]:
    """The value, wall time and CPU time (s) of ``function()``: on a shared machine the
    wall time also counts the time other processes hold the core, the CPU time not."""
    started, cpu = time.perf_counter(), time.process_time()
    value = function()
    return value, time.perf_counter() - started, time.process_time() - cpu


def _peak(function: Callable[[], T]) -> tuple[T, float]:
    """The value and peak traced memory (MiB) of ``function()``."""
    tracemalloc.start()
    try:
        value = function()
        peak = tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()
    return value, peak


def _merged(databases: list[Database]) -> Database:
    return Database(tuple(lit for db in databases for lit in db.literals))


def _stream(
    learner: CumulativeLearner, steps: list[Database]
) -> tuple[list[float], list[float], float]:
    """Learn ``steps`` in order: the wall and CPU times of all but the last, and the peak
    traced memory of the last."""
    timed = [_timed(lambda: learner.learn(evidence=step)) for step in steps[:-1]]  # noqa: B023
    _, peak = _peak(lambda: learner.learn(evidence=steps[-1]))
    return [t[1] for t in timed], [t[2] for t in timed], peak


def scale_run(config: ScaleConfig, run: int) -> dict[str, Any]:
    """One run: synthetic objects streamed in steps of ``step_objects``; ``rows`` holds, per learner
    and size of ``sizes``, the steps' median, mean and maximum wall time, their median CPU time,
    the traced step's peak memory (MiB) and the test AUC (and the same for batch retraining, with
    ``batch``)."""
    data = dataset(config.affordances)
    step_objects = config.step_objects
    objects = resample_objects(
        data, config.sizes[-1], seed=int(np.random.default_rng([config.seed, run]).integers(2**31))
    )
    truth = data.true_atoms()
    rows: list[dict[str, Any]] = []
    for label, learner_config in learner_configs(config, data.query):
        learner = CumulativeLearner.from_mln(data.mln, learner_config)
        for before, size in pairwise((0, *config.sizes)):
            steps = [
                _merged(objects[start : start + step_objects])
                for start in range(before, size, step_objects)
            ]
            times, cpu, peak = _stream(learner, steps)
            auc = score(learner.query(data.test), truth, config.metric)
            rows.append(
                {
                    "run": run,
                    "learner": label,
                    "objects_seen": size,
                    "steps": size // step_objects,
                    "timed_steps": len(times),
                    "step_s": float(np.median(times)),
                    "step_mean_s": float(np.mean(times)),
                    "step_max_s": float(np.max(times)),
                    "step_cpu_s": float(np.median(cpu)),
                    "step_peak_mib": peak,
                    "auc": auc,
                }
            )
    if config.batch:
        for size in config.sizes:
            seen = _merged(objects[:size])
            learned, seconds, cpu_seconds = _timed(
                lambda: learn_weights(data.mln, [seen], query=[data.query])  # noqa: B023
            )
            _, peak = _peak(lambda: learn_weights(data.mln, [seen], query=[data.query]))  # noqa: B023
            result = infer(learned.mln, [data.test], query=[data.query])
            rows.append(
                {
                    "run": run,
                    "learner": "batch-discriminative",
                    "objects_seen": size,
                    "step_s": seconds,
                    "step_cpu_s": cpu_seconds,
                    "step_peak_mib": peak,
                    "auc": score(result, truth, config.metric),
                }
            )
    return {"run": run, "order": [], "rows": rows}
