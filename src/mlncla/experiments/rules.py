"""Learning the rules, not only their weights (``mlncla experiment rules``).

Each run shuffles the training objects and feeds them in steps of ``batch_size`` (8 steps
of 5). The learners:

* ``OSL-<strategy>``: a knowledge base that starts from the predicate declarations only
  (no formula) and learns with ``training="osl"`` (online structure learning,
  :mod:`mlncla.knowledge.osl`), conflicts resolved by the strategy;
* ``batch-structure``: batch discriminative structure learning
  (``learn_structure(..., discriminative=True)``) from the declarations, re-run on all the
  objects seen so far at every step;
* ``templates-<strategy>``: the paper's five hand-written templates, weights learned by
  the cumulative learner (the reference).

After every step: ROC AUC over the test (object, affordance) pairs, the clauses the model
holds and the step's time. Then one *all-known* step: the first step's objects again,
all their atoms again (nothing unknown), which the paper's rule turns into a
structure-learning step (``report.mode == "structure"``: for OSL, its pathfinding and
weights as in every step; for the templates, the Kok & Domingos search bounded by a
count of scored candidates).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from mlncla.experiments.common import LearnerSettings, dataset, score
from mlncla.inference import infer
from mlncla.knowledge import CumulativeLearner, KnowledgeList, LearnerConfig
from mlncla.model.mln import MLN
from mlncla.options import Flag, Integer, validate
from mlncla.structure import learn_structure

__all__ = ["RulesConfig", "rules_run"]

# Every test object is scored on its affordances given its other atoms; OSL's modes are
# the defaults (``#`` on the declared domains, ``-`` on the objects).
RULES_STRATEGIES = ("naive", "balanced", "laplace")


@dataclass(frozen=True, kw_only=True)
class RulesConfig(LearnerSettings):
    """The rules experiment's settings (see the module): ``runs`` orders of the training objects fed
    in steps of ``batch_size``; OSL's clauses have at most ``max_literals`` literals; ``objects``
    > 0 streams only that many objects of each order; the first ``batch_structure_runs`` runs
    also re-run batch structure learning; ``templates``: also run the hand-written templates,
    their all-known step's search bounded by ``structure_max_scored`` candidates."""

    runs: int = 3
    batch_size: int = 5
    strategies: tuple[str, ...] = RULES_STRATEGIES
    max_literals: int = 2  # OSL's clauses: one evidence literal and the affordance
    objects: int = 0  # stream only the first this many of each order (0: all)
    # the templates' all-known step: a Kok & Domingos search over 1,414 formulas, bounded
    # (about 5 s of CPU at 500 candidates; the learner's default 20,000 takes minutes)
    structure_max_scored: int = 500
    batch_structure_runs: int = 1  # runs that also re-run batch structure learning
    templates: bool = True

    def __post_init__(self) -> None:
        super().__post_init__()
        validate(
            self,
            runs=Integer(low=1),
            batch_size=Integer(low=1),
            max_literals=Integer(low=2, high=6),
            objects=Integer(low=0),
            structure_max_scored=Integer(low=1),
            batch_structure_runs=Integer(low=0),
            templates=Flag(),
        )


def _declarations(mln: MLN) -> MLN:
    return MLN.from_templates(mln.signature, [])


def rules_run(config: RulesConfig, run: int) -> dict[str, Any]:
    """One run: a shuffled order of the training objects, every learner on it."""
    data = dataset(config.affordances)
    rng = np.random.default_rng([config.seed, run])
    order = [str(o) for o in rng.permutation(np.array(data.train_objects, dtype=object))]
    order = order[: config.objects or None]
    steps = [order[i : i + config.batch_size] for i in range(0, len(order), config.batch_size)]
    truth = data.true_atoms()
    rows: list[dict[str, Any]] = []

    def record(
        label: str, k: int, seen: int, auc: float, clauses: int, seconds: float, mode: str
    ) -> None:
        rows.append(
            {
                "run": run,
                "learner": label,
                "step": k,
                "objects_seen": seen,
                "auc": auc,
                "clauses": clauses,
                "learn_time": seconds,
                "mode": mode,
            }
        )

    declarations = _declarations(data.mln)
    learners: list[tuple[str, CumulativeLearner]] = []
    for strategy in config.strategies:
        osl = LearnerConfig(
            strategy=strategy,
            query=(data.query,),
            count_mode=config.count_mode,
            prior_mean=config.prior_mean,
            training="osl",
            osl_max_literals=config.max_literals,
        )
        empty = KnowledgeList(declarations.signature)
        learners.append((f"OSL-{strategy}", CumulativeLearner(empty, osl)))
    if config.templates:
        for strategy in config.strategies:
            reference = LearnerConfig(
                strategy=strategy,
                query=(data.query,),
                count_mode=config.count_mode,
                prior_mean=config.prior_mean,
                unit_clauses=config.unit_clauses,
                structure_max_scored=config.structure_max_scored,
            )
            learners.append(
                (f"templates-{strategy}", CumulativeLearner.from_mln(data.mln, reference))
            )
    # the last step, all known: the first step's objects again
    stream = [*steps, steps[0]]
    for label, learner in learners:
        for k, objects in enumerate(stream, start=1):
            started = time.perf_counter()
            report = learner.learn(evidence=data.training(objects))
            seconds = time.perf_counter() - started
            auc = score(learner.query(data.test), truth, config.metric)
            seen = min(k * config.batch_size, len(order))
            formulas = len(learner.to_mln().formulas)
            record(label, k, seen, auc, formulas, seconds, report.mode)
    if run < config.batch_structure_runs:
        for k in range(1, len(steps) + 1):
            seen_objects = order[: k * config.batch_size]
            started = time.perf_counter()
            learned = learn_structure(
                declarations,
                [data.training(seen_objects)],
                query=[data.query],
                discriminative=True,
                folds=min(5, len(seen_objects)),
            )
            seconds = time.perf_counter() - started
            result = infer(learned.mln, [data.test], query=[data.query])
            auc = score(result, truth, config.metric)
            formulas = len(learned.mln.formulas)
            record("batch-structure", k, len(seen_objects), auc, formulas, seconds, "batch")
    return {"run": run, "order": order, "rows": rows, "pairs": []}


def plot_rules(results: dict[str, Any], folder: Any) -> list[Any]:
    """Test AUC and clauses held per step, one line per learner (the last step: all known)."""
    from matplotlib.figure import Figure

    from mlncla.experiments.plots import _save

    figure = Figure(figsize=(11, 4.5))
    auc_axes, clause_axes = figure.subplots(1, 2)
    for axes, key, label in (
        (auc_axes, "summary", "test ROC AUC"),
        (clause_axes, "clause_summary", "formulas held"),
    ):
        learners = list(dict.fromkeys(r["learner"] for r in results[key]))
        for learner in learners:
            points = sorted((r["step"], r["mean"]) for r in results[key] if r["learner"] == learner)
            axes.plot([p[0] for p in points], [p[1] for p in points], marker="o", label=learner)
        axes.set_xlabel("step (the last: all known, the first objects again)")
        axes.set_ylabel(label)
        axes.grid(alpha=0.3)
    clause_axes.set_yscale("log")
    auc_axes.legend(fontsize=7)
    figure.suptitle("Learning the rules from the declarations (zhu2014)")
    return _save(figure, folder, "rules")
