"""The Laplace precision learn_weights returns, and the AdaGrad optimizer."""

from __future__ import annotations

import numpy as np
import pytest

from mlncla.errors import MlnclaError
from mlncla.learning import learn_weights
from mlncla.learning.cll import ConditionalLikelihood
from mlncla.learning.data import training_worlds
from mlncla.learning.objective import Penalized
from mlncla.learning.pll import PseudoLikelihood
from mlncla.options import OptionError
from mlncla.syntax import parse_database, parse_mln

MODEL = """o = {A, B, C, D, E}
c = {Red, Blue}
Colour(o, c)
Likes(o)
Colour(x, +k) => Likes(x)
Likes(x)
"""
DB = (
    "Colour(A, Red)\nColour(B, Red)\nColour(C, Blue)\nColour(D, Blue)\nColour(E, Red)\n"
    "Likes(A)\nLikes(B)\nLikes(D)\n"
)


def _objective(method: str):  # type: ignore[no-untyped-def]
    mln = parse_mln(MODEL)
    worlds = training_worlds(mln, [parse_database(DB)])
    mln = mln.with_signature(worlds[0].signature)
    if method == "discriminative":
        return mln, ConditionalLikelihood.from_worlds(mln, worlds, ["Likes"])
    return mln, PseudoLikelihood.from_worlds(mln, worlds)


@pytest.mark.parametrize("method", ["discriminative", "generative"])
@pytest.mark.parametrize("stdev", [2.0, 0.5])
def test_precision_is_the_curvature_of_the_negative_log_posterior(
    method: str, stdev: float
) -> None:
    mln, objective = _objective(method)
    db = parse_database(DB)
    query = ["Likes"] if method == "discriminative" else []
    result = learn_weights(
        mln,
        [db],
        method=method,
        query=query,
        prior_stdev=stdev,
        curvature="full",
        gradient_tolerance=1e-10,
    )
    assert result.precision is not None and result.precision_matrix is not None
    n = len(mln)
    w = np.array(result.mln.weights)
    problem = Penalized(objective, w.copy(), np.arange(n), np.array(mln.weights), np.full(n, stdev))
    # the learned weights are the optimum, and the precision is minus the Hessian there,
    # against central differences of the gradient
    assert np.max(np.abs(problem.value_and_gradient(w)[1])) < 1e-6
    h = 1e-6
    numeric = np.empty((n, n))
    for i in range(n):
        e = np.zeros(n)
        e[i] = h
        numeric[:, i] = -(
            problem.value_and_gradient(w + e)[1] - problem.value_and_gradient(w - e)[1]
        )
        numeric[:, i] /= 2 * h
    np.testing.assert_allclose(result.precision_matrix, numeric, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(result.precision, np.diag(numeric), rtol=1e-5, atol=1e-7)
    # the prior alone bounds it from below
    assert np.all(result.precision >= 1.0 / stdev**2 - 1e-12)


def test_precision_is_nan_for_fixed_formulas_and_absent_by_default() -> None:
    mln, _ = _objective("discriminative")
    db = parse_database(DB)
    plain = learn_weights(mln, [db], query=["Likes"])
    assert plain.precision is None and plain.precision_matrix is None
    result = learn_weights(mln, [db], query=["Likes"], fixed=[0], curvature="diagonal")
    assert result.precision is not None and result.precision_matrix is None
    assert np.isnan(result.precision[0]) and np.all(np.isfinite(result.precision[1:]))


def test_unknown_curvature_and_bad_learning_rate_are_refused() -> None:
    mln, _ = _objective("discriminative")
    db = parse_database(DB)
    with pytest.raises(
        OptionError,
        match=r"LearningOptions.curvature must be one of 'none', 'diagonal', 'full', got 'diag'",
    ):
        learn_weights(mln, [db], query=["Likes"], curvature="diag")
    with pytest.raises(
        OptionError, match=r"LearningOptions.learning_rate must be a number > 0.0 or None, got -1"
    ):
        learn_weights(mln, [db], query=["Likes"], learning_rate=-1)


def test_adagrad_takes_the_given_number_of_normalised_steps() -> None:
    mln, objective = _objective("discriminative")
    db = parse_database(DB)
    start = np.array(mln.weights)
    one = learn_weights(
        mln, [db], query=["Likes"], optimizer="adagrad", max_iterations=1, learning_rate=0.3
    )
    # the first AdaGrad step moves every weight by the rate, along its gradient's sign
    _, gradient = Penalized(
        objective, start, np.arange(len(mln)), start, np.full(len(mln), 2.0)
    ).value_and_gradient(start)
    np.testing.assert_allclose(one.mln.weights - start, 0.3 * np.sign(gradient), atol=1e-6)
    assert one.iterations == 1 and len(one.trace) == 1
    # many steps approach the optimum the default optimizer finds
    exact = learn_weights(mln, [db], query=["Likes"])
    many = learn_weights(
        mln, [db], query=["Likes"], optimizer="adagrad", max_iterations=3000, learning_rate=0.5
    )
    np.testing.assert_allclose(many.mln.weights, exact.mln.weights, atol=1e-3)


def test_adagrad_resumed_from_its_accumulator_is_one_longer_run() -> None:
    mln, _ = _objective("discriminative")
    db = parse_database(DB)
    options = {"query": ["Likes"], "optimizer": "adagrad", "learning_rate": 0.3}
    whole = learn_weights(mln, [db], max_iterations=5, **options)
    first = learn_weights(mln, [db], max_iterations=2, **options)
    assert first.accumulator is not None and np.all(first.accumulator > 0)
    resumed = learn_weights(
        first.mln.with_weights(first.mln.weights),
        [db],
        max_iterations=3,
        accumulator=first.accumulator,
        prior_mean=tuple(mln.weights),  # the first run's prior, not centred on its result
        **options,
    )
    np.testing.assert_allclose(resumed.mln.weights, whole.mln.weights, atol=1e-12)
    np.testing.assert_allclose(resumed.accumulator, whole.accumulator, atol=1e-12)
    restarted = learn_weights(
        first.mln, [db], max_iterations=3, prior_mean=tuple(mln.weights), **options
    )
    assert not np.allclose(restarted.mln.weights, whole.mln.weights)


def test_adagrad_with_l1_is_the_forward_backward_step_and_zeroes_unsupported_weights() -> None:
    mln, objective = _objective("discriminative")
    db = parse_database(DB)
    start = np.array(mln.weights)
    rate, l1 = 0.3, 0.05
    one = learn_weights(
        mln,
        [db],
        query=["Likes"],
        optimizer="adagrad",
        max_iterations=1,
        learning_rate=rate,
        l1_penalty=l1,
    )
    # the naive twin of one forward-backward step from w = 0: a gradient step of the rate
    # along each gradient's sign, then the soft threshold rate * l1 / |g|
    _, g = Penalized(
        objective, start, np.arange(len(mln)), start, np.full(len(mln), 2.0)
    ).value_and_gradient(start)
    scale = rate / (np.abs(g) + 1e-8)
    step = start + scale * g
    expected = np.sign(step) * np.maximum(np.abs(step) - scale * l1, 0.0)
    np.testing.assert_allclose(one.mln.weights, expected, atol=1e-12)
    # a strong penalty drives every weight to exactly 0 and keeps it there
    zero = learn_weights(
        mln,
        [db],
        query=["Likes"],
        optimizer="adagrad",
        max_iterations=20,
        learning_rate=rate,
        l1_penalty=100.0,
    )
    assert np.all(zero.mln.weights == 0.0)


def test_a_bad_accumulator_is_refused() -> None:
    mln, _ = _objective("discriminative")
    db = parse_database(DB)
    with pytest.raises(MlnclaError, match=r"^accumulator must hold 3 sums of squares"):
        learn_weights(mln, [db], query=["Likes"], optimizer="adagrad", accumulator=[1.0])
    with pytest.raises(OptionError, match=r"LearningOptions.l1_penalty must be a number >= 0"):
        learn_weights(mln, [db], query=["Likes"], l1_penalty=-1.0)


def test_a_full_prior_precision_is_the_prior_and_adds_to_the_posterior() -> None:
    mln, objective = _objective("discriminative")
    db = parse_database(DB)
    n = len(mln)
    rng = np.random.default_rng(1)
    factor = rng.normal(size=(n, n))
    prior = factor @ factor.T / n + 0.3 * np.eye(n)  # symmetric positive definite
    mean = rng.normal(size=n)
    result = learn_weights(
        mln,
        [db],
        query=["Likes"],
        prior_mean=mean,
        prior_precision=prior,
        curvature="full",
        gradient_tolerance=1e-10,
    )
    w = np.array(result.mln.weights)
    # the optimum of CLL(w) - (w - mean)' prior (w - mean) / 2 ...
    _, gradient = objective.value_and_gradient(w)
    np.testing.assert_allclose(gradient - prior @ (w - mean), 0.0, atol=1e-6)
    # ... and its precision, the prior's plus the data's curvature
    assert result.precision_matrix is not None
    np.testing.assert_allclose(
        result.precision_matrix, prior - objective.hessian_matrix(w), rtol=1e-9, atol=1e-12
    )
    with pytest.raises(MlnclaError, match=rf"prior_precision must be a {n} x {n} matrix"):
        learn_weights(mln, [db], query=["Likes"], prior_precision=np.eye(n + 1))
