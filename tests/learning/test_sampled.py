"""Discriminative learning on components too large to enumerate: MC-SAT gradients."""

from __future__ import annotations

import numpy as np

from mlncla.inference.algorithms import effective_sample_size
from mlncla.learning import learn_weights
from mlncla.learning.cll import ConditionalLikelihood, SumObjective, conditional_likelihood
from mlncla.learning.data import training_worlds
from mlncla.learning.sampled import SampledConditionalLikelihood
from mlncla.syntax import parse_database, parse_mln

MODEL = """person = {A, B, C, D, E, F}
Smokes(person)
Cancer(person)
Friends(person, person)
0.4 Smokes(x) => Cancer(x)
0.9 Friends(x, y) => (Smokes(x) <=> Smokes(y))
-0.3 Smokes(x)
"""
DB = "Friends(A,B)\nFriends(B,C)\nFriends(C,D)\nFriends(D,E)\nFriends(E,F)\n" + (
    "Smokes(A)\nSmokes(B)\nSmokes(C)\nCancer(A)\nCancer(C)\nCancer(E)\n"
)
QUERY = ["Smokes", "Cancer"]


def _worlds():  # type: ignore[no-untyped-def]
    mln = parse_mln(MODEL)
    worlds = training_worlds(mln, [parse_database(DB)])
    return mln.with_signature(worlds[0].signature), worlds


def test_sampled_gradient_matches_exact_within_its_standard_error() -> None:
    mln, worlds = _worlds()
    w = np.array(mln.weights)
    exact = ConditionalLikelihood.from_worlds(mln, worlds, QUERY, exact_max_atoms=12)
    sampled = conditional_likelihood(mln, worlds, QUERY, exact_max_atoms=3, samples=4000, seed=5)
    assert isinstance(sampled, SumObjective)
    part = next(p for p in sampled.parts if isinstance(p, SampledConditionalLikelihood))
    value, gradient = sampled.value_and_gradient(w)
    assert np.isnan(value)
    _, expected = exact.value_and_gradient(w)
    variance = -exact.hessian_diagonal(w)
    counts = part._counts(w)
    n_eff = effective_sample_size(counts)  # type: ignore[arg-type]
    tolerance = 4 * np.sqrt(variance / n_eff) + 1e-9
    assert np.all(np.abs(gradient - expected) <= tolerance), (gradient, expected, tolerance)


def test_learning_with_sampled_components_is_reproducible_and_converges() -> None:
    mln, _ = _worlds()
    db = parse_database(DB)
    first = learn_weights(mln, [db], query=QUERY, exact_max_atoms=3, samples=500, seed=2)
    second = learn_weights(mln, [db], query=QUERY, exact_max_atoms=3, samples=500, seed=2)
    np.testing.assert_array_equal(first.mln.weights, second.mln.weights)
    assert first.converged


def test_lbfgs_refuses_sampled_objectives() -> None:
    import pytest

    from mlncla.errors import MlnclaError

    mln, _ = _worlds()
    with pytest.raises(MlnclaError, match="lbfgs needs objective values"):
        learn_weights(mln, [parse_database(DB)], query=QUERY, exact_max_atoms=3, optimizer="lbfgs")
