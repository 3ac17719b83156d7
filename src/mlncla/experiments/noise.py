"""Study ``noise``: a fraction p of the atoms of one predicate flipped -- the visual
attributes, the categories (``IsA``) or the affordance labels -- in the test evidence
only ("test") or in the training and test evidence ("all").

Flipping an atom P(o, v) makes a listed value absent or an absent one present,
independently for every object and value with probability p (the databases list true
atoms, the rest are false: closed world). The test evidence holds no affordance (it is
the query), so affordances are flipped in the training data only (setting "all").
Each run draws the noise and an order of the training objects; the cumulative learners
see 8 steps of 5 objects and are scored after the last; the batch learners train on all
40 (noisy) objects. Without noise (p = 0) every (predicate, setting) is the same data:
it is learned once per run and reported under each.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from mlncla.datasets import ObjectDataset
from mlncla.experiments.common import LearnerSettings, dataset, learner_configs, score
from mlncla.inference import infer
from mlncla.knowledge import CumulativeLearner
from mlncla.learning import learn_weights
from mlncla.model.evidence import Database, GroundLiteral
from mlncla.options import Each, Flag, Integer, OneOf, Real, validate

__all__ = ["PREDICATES", "NoiseConfig", "conditions", "flip_atoms", "noise_run", "panels"]

SETTINGS = ("test", "all")
# the predicates a run may flip; the position is part of the noise draw's seed (the
# first one's draws are those of the study when it flipped visual attributes only)
PREDICATES = ("HasVisualAttribute", "IsA", "HasAffordance")


@dataclass(frozen=True, kw_only=True)
class NoiseConfig(LearnerSettings):
    """The ``noise`` study's settings (see the module): ``runs`` draws of the noise and the object
    order; the flip probabilities ``levels``; the ``settings`` (``"test"``, ``"all"``) and
    ``predicates`` flipped; cumulative learners fed in steps of ``batch_size``; ``baselines``:
    also train the batch learners."""

    runs: int = 5
    levels: tuple[float, ...] = (0.0, 0.1, 0.2)
    settings: tuple[str, ...] = SETTINGS
    predicates: tuple[str, ...] = PREDICATES
    batch_size: int = 5
    baselines: bool = True
    strategies: tuple[str, ...] = ("naive", "conservative", "balanced", "bayes", "laplace")

    def __post_init__(self) -> None:
        super().__post_init__()
        validate(
            self,
            runs=Integer(low=1),
            levels=Each(Real(low=0.0, high=1.0), nonempty=True),
            settings=Each(OneOf(*SETTINGS), nonempty=True),
            predicates=Each(OneOf(*PREDICATES), nonempty=True),
            batch_size=Integer(low=1),
            baselines=Flag(),
        )


def flip_atoms(
    database: Database,
    predicate: str,
    constants: tuple[str, ...],
    p: float,
    rng: np.random.Generator,
) -> Database:
    """Flip every atom ``predicate(o, c)`` of every object o of ``database``, for each
    constant c, with probability ``p`` (true atoms are listed, absent ones false).

    >>> from mlncla.syntax import parse_database
    >>> db = parse_database("Colour(Ball, Red)\\nShape(Ball, Round)")
    >>> flipped = flip_atoms(db, "Colour", ("Red", "Blue"), 1.0, np.random.default_rng(0))
    >>> [f"{lit.predicate}({', '.join(lit.args)})" for lit in flipped.literals]
    ['Shape(Ball, Round)', 'Colour(Ball, Blue)']
    """
    objects = list(dict.fromkeys(lit.args[0] for lit in database.literals))
    present = {
        (lit.args[0], lit.args[1])
        for lit in database.literals
        if lit.predicate == predicate and lit.truth == 1
    }
    kept = [lit for lit in database.literals if lit.predicate != predicate]
    for name in objects:
        flips = rng.random(len(constants)) < p
        for constant, flip in zip(constants, flips, strict=True):
            if ((name, constant) in present) != bool(flip):
                kept.append(GroundLiteral(predicate, (name, constant)))
    return Database(tuple(kept), database.source)


def _noisy(
    data: ObjectDataset, config: NoiseConfig, predicate: str, p: float, setting: str, run: int
) -> ObjectDataset:
    domain = data.mln.signature.predicate(predicate).domains[1]
    constants = data.mln.signature.domain(domain).constants
    which = PREDICATES.index(predicate)
    rng = np.random.default_rng([config.seed, run, round(p * 1000), *([which] if which else [])])
    test = flip_atoms(data.test, predicate, constants, p, rng)
    train = data.train
    if setting == "all":
        train = {name: flip_atoms(db, predicate, constants, p, rng) for name, db in train.items()}
    return replace(data, test=test, train=train)


def panels(config: NoiseConfig) -> list[tuple[str, str]]:
    """The (predicate, setting) pairs of the study: the affordances, absent from the test
    evidence, only in the training data ("all")."""
    return [
        (predicate, setting)
        for predicate in config.predicates
        for setting in config.settings
        if predicate != "HasAffordance" or setting != "test"
    ]


def conditions(config: NoiseConfig) -> list[tuple[str, str, float]]:
    """The (predicate, setting, p) a run learns: p = 0 once, then every noisy one.

    >>> conditions(NoiseConfig(levels=(0.0, 0.1), predicates=("IsA", "HasAffordance")))
    [('IsA', 'test', 0.0), ('IsA', 'test', 0.1), ('IsA', 'all', 0.1), ('HasAffordance', 'all', 0.1)]
    """
    out: list[tuple[str, str, float]] = []
    for predicate, setting in panels(config):
        for p in config.levels:
            if p > 0 or not any(q == 0 for _, _, q in out):
                out.append((predicate, setting, p))
    return out


def _scores(
    config: NoiseConfig, data: ObjectDataset, order: list[str], truth: frozenset[str]
) -> list[tuple[str, float]]:
    """(learner, test AUC) of every learner on one (noisy) dataset."""
    steps = [order[i : i + config.batch_size] for i in range(0, len(order), config.batch_size)]
    out = []
    for label, learner_config in learner_configs(config, data.query):
        learner = CumulativeLearner.from_mln(data.mln, learner_config)
        for objects in steps:
            learner.learn(evidence=data.training(objects))
        out.append((label, score(learner.query(data.test), truth, config.metric)))
    if config.baselines:
        for method in ("discriminative", "generative"):
            learned = learn_weights(
                data.mln,
                [data.training(order)],
                method=method,
                query=[data.query] if method == "discriminative" else [],
                add_units=method == "generative",
            )
            result = infer(learned.mln, [data.test], query=[data.query])
            out.append((f"batch-{method}", score(result, truth, config.metric)))
    return out


def noise_run(config: NoiseConfig, run: int) -> dict[str, Any]:
    """One run: an order of the training objects and, per noise level, setting and predicate, the
    noisy data; ``rows`` holds every learner's test AUC on each."""
    clean = dataset(config.affordances)
    rng = np.random.default_rng([config.seed, run])
    order = [str(o) for o in rng.permutation(np.array(clean.train_objects, dtype=object))]
    truth = clean.true_atoms()
    rows: list[dict[str, Any]] = []
    for predicate, setting, p in conditions(config):
        data = _noisy(clean, config, predicate, p, setting, run)
        scores = _scores(config, data, order, truth)
        # the clean data is every (predicate, setting)'s p = 0
        shown = panels(config) if p == 0 else [(predicate, setting)]
        for name, where in shown:
            base = {"run": run, "predicate": name, "setting": where, "noise": p}
            rows += [{**base, "learner": label, "auc": auc} for label, auc in scores]
    return {"run": run, "order": order, "rows": rows}
