"""Joint and online training of a step; the laplace strategy's precisions."""

from __future__ import annotations

import gc
import weakref
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mlncla.knowledge import CumulativeLearner, LearnerConfig
from mlncla.learning import learn_weights
from mlncla.model import Database
from mlncla.options import OptionError
from mlncla.syntax import load_database, load_mln, parse_database, parse_mln
from tests.knowledge.test_learner import QUERY, batches


def _weights(learner: CumulativeLearner) -> dict[Any, float]:
    return {k: t.weight for c in learner.knowledge.categories for k, t in c.triplets.items()}


def _all_training(zhu2014: Path) -> Database:
    return load_database(zhu2014 / "train.db")


def test_one_joint_step_on_all_objects_is_batch_learning(zhu2014: Path) -> None:
    mln = load_mln(zhu2014 / "affordance.mln")
    everything = _all_training(zhu2014)
    batch = learn_weights(mln, [everything], query=QUERY)
    for strategy, training in (("naive", "joint"), ("laplace", None)):
        config = LearnerConfig(strategy=strategy, query=QUERY, training=training)
        learner = CumulativeLearner.from_mln(mln, config)
        report = learner.learn(evidence=everything)
        assert config.training_mode == "joint"
        assert report.methods == dict.fromkeys((1, 2, 3, 4), "discriminative")
        learned, keys = learner.knowledge.to_mln()
        by_key = dict(zip(keys, learned.weights, strict=True))
        batch_keys = learner.knowledge.to_mln()[1]
        np.testing.assert_allclose(
            [by_key[k] for k in batch_keys], _in_key_order(batch.mln, batch_keys), atol=1e-6
        )
    # each category alone (the paper's mode) is not the batch optimum
    alone = CumulativeLearner.from_mln(mln, LearnerConfig(strategy="naive", query=QUERY))
    alone.learn(evidence=everything)
    learned, keys = alone.knowledge.to_mln()
    assert np.max(np.abs(learned.weights - _in_key_order(batch.mln, keys))) > 0.1


def _in_key_order(mln: Any, keys: list[Any]) -> np.ndarray:  # type: ignore[type-arg]
    from mlncla.knowledge.knowledge_list import template_text

    texts = [template_text(t) for t in mln.templates]
    table = {
        (texts[f.template], f.binding): w for f, w in zip(mln.formulas, mln.weights, strict=True)
    }
    return np.array([table[k] for k in keys])


MODEL = """object = {Ball}
Shape(object, shape)
Colour(object, colour)
Aff(object, action)
Use(object, use)
Shape(o, +s) => Aff(o, +a)
Colour(o, +c) => Aff(o, +a)
Colour(o, +c) => Use(o, +u)
"""
STEP = """Shape(Ball, Round)\nShape(Cube, Square)\nColour(Ball, Red)\nColour(Cube, Blue)
Aff(Ball, Throw)\n!Aff(Cube, Throw)\nAff(Cube, Stack)\n!Aff(Ball, Stack)
"""
USE = "Colour(Ball, Red)\nColour(Cube, Blue)\nUse(Ball, Play)\n!Use(Cube, Play)\n"


def test_joint_training_holds_the_untouched_categories_fixed() -> None:
    config = LearnerConfig(strategy="naive", query=("Aff", "Use"), training="joint")
    learner = CumulativeLearner.from_mln(parse_mln(MODEL), config)
    learner.learn(evidence=parse_database(USE))  # trains the Use category only
    before = _weights(learner)
    use = next(c.index for c in learner.knowledge.categories if "Use" in c.predicates())
    report = learner.learn(evidence=parse_database(STEP))
    # the Use category is reached (Colour atoms) but holds no Use atom: untrained, fixed
    assert report.categories_untrained == (use,)
    assert use not in report.methods and len(report.methods) == 2
    after = _weights(learner)
    fixed = learner.knowledge.category(use).triplets
    assert all(after[k] == before[k] for k in fixed)
    assert any(after[k] != before.get(k) for k in after if k not in fixed)


def test_laplace_trains_with_the_stored_precision_and_keeps_the_posterior_one(
    zhu2014: Path,
) -> None:
    mln = load_mln(zhu2014 / "affordance.mln")
    first, second = batches(zhu2014)[:2]
    learner = CumulativeLearner.from_mln(mln, LearnerConfig(strategy="laplace", query=QUERY))
    learner.learn(evidence=first)
    stored, keys = learner.knowledge.to_mln()
    triplets = {k: t for c in learner.knowledge.categories for k, t in c.triplets.items()}
    precision = np.array([triplets[k].precision for k in keys])
    assert np.all(precision >= 0.25 - 1e-12)  # the first step's prior: N(0, 2^2)
    report = learner.learn(evidence=second)
    assert {r.kept for r in report.formulas} == {"new"}
    # the oracle: the whole MLN trained on the second step with N(w1, 1 / precision1)
    expected = learn_weights(
        stored,
        [second],
        query=QUERY,
        prior_mean=np.array(stored.weights),
        prior_stdev=1.0 / np.sqrt(precision),
        curvature="diagonal",
    )
    after = {k: t for c in learner.knowledge.categories for k, t in c.triplets.items()}
    np.testing.assert_allclose([after[k].weight for k in keys], expected.mln.weights, atol=1e-9)
    np.testing.assert_allclose([after[k].precision for k in keys], expected.precision, atol=1e-9)
    # precision only grows: the data's curvature is positive semi-definite
    assert np.all(np.array([after[k].precision for k in keys]) >= precision - 1e-12)
    assert all(after[k].count > triplets[k].count for k in keys)  # z1 + z2


class _Expiring(tuple):  # type: ignore[type-arg]
    """A database's literals that refuse to be read once their step is over."""

    expired = False

    def _check(self) -> None:
        if self.expired:
            raise AssertionError("an earlier step's data was read")

    def __iter__(self):  # type: ignore[no-untyped-def]
        self._check()
        return super().__iter__()

    def __len__(self) -> int:
        self._check()
        return super().__len__()

    def __getitem__(self, item):  # type: ignore[no-untyped-def]
        self._check()
        return super().__getitem__(item)

    def __reduce_ex__(self, protocol):  # type: ignore[no-untyped-def]
        self._check()
        return super().__reduce_ex__(protocol)


class _TrackedDatabase(Database):
    """A database a weak reference can follow (``Database`` itself is slotted)."""


@pytest.mark.parametrize("strategy", ["laplace", "online", "naive"])
def test_a_step_never_reads_or_keeps_earlier_steps_data(zhu2014: Path, strategy: str) -> None:
    mln = load_mln(zhu2014 / "affordance.mln")
    learner = CumulativeLearner.from_mln(mln, LearnerConfig(strategy=strategy, query=QUERY))
    references = []
    for step in batches(zhu2014)[:4]:
        literals = _Expiring(step.literals)
        database = _TrackedDatabase(literals)
        learner.learn(evidence=database)
        literals.expired = True  # from now on, reading this step's atoms fails the test
        references.append(weakref.ref(database))
        del database, literals
        learner.query(load_database(zhu2014 / "test.db"))
    gc.collect()
    assert all(ref() is None for ref in references)  # nothing holds an earlier database


def test_online_training_is_a_few_adagrad_steps_from_the_stored_weights(zhu2014: Path) -> None:
    mln = load_mln(zhu2014 / "affordance.mln")
    first, second = batches(zhu2014)[:2]
    config = LearnerConfig(strategy="online", query=QUERY, online_passes=3, online_rate=0.2)
    assert config.training_mode == "online"
    learner = CumulativeLearner.from_mln(mln, config)
    learner.learn(evidence=first)
    stored, keys = learner.knowledge.to_mln()
    before = {k: t for c in learner.knowledge.categories for k, t in c.triplets.items()}
    sums = np.array([before[k].accumulator or 0.0 for k in keys])
    assert sums.max() > 0  # the first step's squared gradients, kept in the triplets
    report = learner.learn(evidence=second)
    assert set(report.methods.values()) == {"discriminative"}
    expected = learn_weights(
        stored,
        [second],
        query=QUERY,
        optimizer="adagrad",
        max_iterations=3,
        learning_rate=0.2,
        accumulator=sums,
    )
    after = {k: t for c in learner.knowledge.categories for k, t in c.triplets.items()}
    np.testing.assert_allclose([after[k].weight for k in keys], expected.mln.weights, atol=1e-12)
    assert expected.accumulator is not None
    learned = ~np.isnan(expected.accumulator)
    np.testing.assert_allclose(
        [after[k].accumulator or 0.0 for k, keep in zip(keys, learned, strict=True) if keep],
        expected.accumulator[learned],
        atol=1e-12,
    )
    # Starting each step from zero sums (the old baseline) gives other weights.
    reset = learn_weights(
        stored, [second], query=QUERY, optimizer="adagrad", max_iterations=3, learning_rate=0.2
    )
    assert not np.allclose(reset.mln.weights, expected.mln.weights)


def test_bad_training_options_are_refused() -> None:
    with pytest.raises(
        OptionError,
        match=r"^LearnerConfig.training must be one of None, 'category', 'joint', 'online', "
        r"'osl', "
        r"got 'jont'",
    ) as raised:
        LearnerConfig(training="jont")
    assert raised.value.hint == "did you mean 'joint'?"
    with pytest.raises(
        OptionError, match=r"^LearnerConfig.online_passes must be an integer >= 1, got 0"
    ):
        LearnerConfig(online_passes=0)
    with pytest.raises(
        OptionError, match=r"^LearnerConfig.online_rate must be a number > 0.0, got 0.0"
    ):
        LearnerConfig(online_rate=0.0)
    assert LearnerConfig(strategy="laplace", training="category").training_mode == "category"
    assert LearnerConfig(strategy="balanced").training_mode == "category"
