"""The "learning new formulas" experiment (paper, Fig. 3b).

The learner starts knowing the domains and the query predicate only. Each of 5 steps adds
one of the 5 formula templates with the declarations of its predicates, and a database of
the training objects (all of them). What that database holds is ``step_data``:

* ``known`` (the paper's description, "the cumulative learner learns a new predicate in
  each step"): the new formula's predicates *and* every predicate known so far, so the
  categories learned earlier are retrained on their own evidence, and the strategies
  have old and new weights to reconcile;
* ``new``: the new formula's predicates only. An earlier category then sees none of
  its property predicate, which is open, so its formulas are not retrained (except the
  ones the new formula's predicates reach), and every strategy gives the same model.

After each step the query predicate is predicted for the test objects given the test
evidence *of the predicates known so far*, so AUCs compare within a step, not across
steps. Each run uses another formula order; per-step baselines are batch learners
trained on the same formulas and the evidence of every known predicate. Each row also
counts the formulas the step retrained (trained in an earlier step too), by template,
and the largest change retraining made to a weight.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import partial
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
from mlncla.knowledge.report import StepReport
from mlncla.learning import learn_weights
from mlncla.logic.analysis import predicates
from mlncla.model.mln import MLN
from mlncla.model.signature import Signature
from mlncla.options import Flag, Integer, OneOf, validate

__all__ = ["STEP_DATA", "FormulasConfig", "formulas_run"]

STEP_DATA = ("known", "new")


@dataclass(frozen=True, kw_only=True)
class FormulasConfig(LearnerSettings):
    """The formulas experiment's settings (see the module): ``runs`` orders of the five templates;
    ``baselines``: also train the per-step batch learners; ``step_data``: what each step's
    database holds (``"known"`` or ``"new"``)."""

    runs: int = 5
    strategies: tuple[str, ...] = ("naive", "conservative", "balanced", "bayes")
    baselines: bool = True
    step_data: str = "known"  # see the module docstring

    def __post_init__(self) -> None:
        super().__post_init__()
        validate(self, runs=Integer(low=1), baselines=Flag(), step_data=OneOf(*STEP_DATA))


def _signature(base: Signature, names: set[str]) -> Signature:
    return Signature(base.domains, tuple(p for p in base.predicates if p.name in names))


def _template_of(formula: str, templates: dict[frozenset[str], int]) -> str:
    """The template ("1"-"5") a printed formula comes from (the five have distinct
    predicate sets), or "unit" for the query predicate's unit clause."""
    number = templates.get(frozenset(re.findall(r"(\w+)\(", formula)))
    return "unit" if number is None else str(number)


def _retraining(
    report: StepReport, trained_before: set[str], templates: dict[frozenset[str], int]
) -> dict[str, Any]:
    """What the step retrained: formulas it trained that an earlier step trained too."""
    trained = [f for f in report.formulas if f.weight_trained is not None]
    again = [f for f in trained if f.formula in trained_before]
    trained_before.update(f.formula for f in trained)
    changes = [
        abs(f.weight_trained - f.weight_before)
        for f in again
        if f.weight_trained is not None and f.weight_before is not None
    ]
    return {
        "trained": len(trained),
        "retrained": len(again),
        "retrained_templates": "+".join(
            sorted({_template_of(f.formula, templates) for f in again})
        ),
        "retrained_max_change": max(changes, default=float("nan")),
    }


def formulas_run(config: FormulasConfig, run: int) -> dict[str, Any]:
    """One run: a shuffled order of the five templates, every learner on it; ``rows`` holds each
    step's test AUC, learning time and what the step retrained."""
    data = dataset(config.affordances)
    templates = data.mln.templates
    rng = np.random.default_rng([config.seed, run])
    order = [int(i) for i in rng.permutation(len(templates))]
    truth = data.true_atoms()
    full = data.mln.signature
    start = MLN.from_templates(_signature(full, {data.query}), [])
    numbers = {frozenset(predicates(t.formula)): i + 1 for i, t in enumerate(templates)}
    rows: list[dict[str, Any]] = []
    for label, learner_config in learner_configs(config, data.query):
        learner = CumulativeLearner.from_mln(start, learner_config)
        known: set[str] = {data.query}
        trained_before: set[str] = set()
        for k, t in enumerate(order, start=1):
            names = set(predicates(templates[t].formula))
            known |= names
            step = MLN.from_templates(_signature(full, known), [templates[t]])
            given = known if config.step_data == "known" else names
            evidence = data.training(data.train_objects, given)
            report, learn_time = timed(lambda: learner.learn(step, evidence))  # noqa: B023
            result = learner.query(data.test_evidence(known - {data.query}))
            rows.append(
                {
                    "run": run,
                    "learner": label,
                    "step": k,
                    "formula": t + 1,
                    "auc": score(result, truth, config.metric),
                    "learn_time": learn_time,
                    **_retraining(report, trained_before, numbers),
                }
            )
    if config.baselines:
        known = {data.query}
        for k, t in enumerate(order, start=1):
            known |= set(predicates(templates[t].formula))
            chosen = [templates[i] for i in order[:k]]
            mln = MLN.from_templates(_signature(full, known), chosen)
            evidence = data.training(data.train_objects, known)
            test = data.test_evidence(known - {data.query})
            for method in ("discriminative", "generative"):
                query = [data.query] if method == "discriminative" else []
                learned, seconds = timed(
                    partial(
                        learn_weights,
                        mln,
                        [evidence],
                        method=method,
                        query=query,
                        add_units=method == "generative",
                    )
                )
                result = infer(learned.mln, [test], query=[data.query])
                rows.append(
                    {
                        "run": run,
                        "learner": f"batch-{method}",
                        "step": k,
                        "formula": t + 1,
                        "auc": score(result, truth, config.metric),
                        "learn_time": seconds,
                    }
                )
    return {"run": run, "order": [t + 1 for t in order], "rows": rows, "pairs": []}
