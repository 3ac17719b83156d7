"""Compiled kernels against their naive twins; exact inference against brute force."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mlncla.grounding import find_components, ground
from mlncla.grounding.reference import enumerate_marginals
from mlncla.inference import SamplerOptions, infer
from mlncla.inference.algorithms import run_gibbs, run_mcsat
from mlncla.inference.reference import gibbs_twin, mcsat_twin
from mlncla.inference.subnetwork import LocalNetwork, select_components
from mlncla.model import Evidence
from mlncla.syntax import parse_database, parse_mln
from tests.random_models import evidence_text, model_text

SMOKERS = """person = {Anna, Bob, Chris, Dan}
Smokes(person)
Cancer(person)
Friends(person, person)
face = {F1, F2, F3}
Die(person, face!)
1.5 Smokes(x) => Cancer(x)
1.1 Friends(x, y) => (Smokes(x) <=> Smokes(y))
-0.8 Cancer(x) ^ Die(x, F1)
0.4 Die(x, F3) v Smokes(x)
"""
FRIENDS = "Friends(Anna, Bob)\nFriends(Bob, Anna)\nFriends(Chris, Dan)\nSmokes(Anna)\n"


def _local() -> LocalNetwork:
    mln = parse_mln(SMOKERS)
    evidence = Evidence.from_databases(
        mln.signature, [parse_database(FRIENDS)], query=["Smokes", "Cancer", "Die"]
    )
    network = ground(mln, evidence)
    components = find_components(network)
    return select_components(network, components, np.arange(components.count), network.mln.weights)


@pytest.mark.parametrize("seed", [0, 7])
def test_mcsat_kernel_equals_pure_python_twin(seed: int) -> None:
    local = _local()
    assert local.n_blocks > 0 and local.n_factors > 0
    options = SamplerOptions(samples=40, burn_in=5, seed=seed, walk_steps=9)
    compiled = run_mcsat(local, options)
    chain = mcsat_twin(local, samples=40, burn_in=5, seed=seed, walk_steps=9)
    np.testing.assert_array_equal(compiled.marginals, chain.mean(axis=0))
    np.testing.assert_array_equal(compiled.state, chain[-1])


@pytest.mark.parametrize("seed", [1, 5])
def test_gibbs_kernel_equals_pure_python_twin(seed: int) -> None:
    local = _local()
    compiled = run_gibbs(local, SamplerOptions(samples=40, burn_in=5, seed=seed))
    chain = gibbs_twin(local, samples=40, burn_in=5, seed=seed)
    np.testing.assert_array_equal(compiled.marginals, chain.mean(axis=0))
    np.testing.assert_array_equal(compiled.state, chain[-1])


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(model=model_text(allow_hard=True), db=evidence_text(max_unknown=8))
def test_exact_inference_equals_brute_force(model: str, db: str) -> None:
    mln = parse_mln(model)
    evidence = Evidence.from_databases(
        mln.signature, [parse_database(db)], query=["P", "Q", "R", "S"]
    )
    try:
        expected = enumerate_marginals(mln, evidence)
    except ValueError:  # the hard formulas admit no world
        return
    result = infer(mln, evidence, query=["P", "Q", "R", "S"], method="exact")
    marginals = result.marginals()
    assert set(marginals) == set(expected)
    for atom, p in expected.items():
        assert marginals[atom] == pytest.approx(p, abs=1e-9), atom


@given(seed=st.integers(0, 2**32 - 1))
@settings(max_examples=5, deadline=None)
def test_same_seed_same_output(seed: int) -> None:
    mln = parse_mln(SMOKERS)
    evidence = Evidence.from_databases(
        mln.signature, [parse_database(FRIENDS)], query=["Smokes", "Cancer", "Die"]
    )
    for method in ("mcsat", "gibbs", "map"):
        first = infer(
            mln, evidence, query=["Smokes"], method=method, samples=50, seed=seed, exact_max_atoms=0
        )
        second = infer(
            mln, evidence, query=["Smokes"], method=method, samples=50, seed=seed, exact_max_atoms=0
        )
        np.testing.assert_array_equal(first.probabilities, second.probabilities)
