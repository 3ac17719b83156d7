"""Compiled kernels against their naive twins; exact inference against brute force."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mlncla.grounding import find_components, ground
from mlncla.grounding.reference import enumerate_marginals
from mlncla.inference import infer
from mlncla.inference.gibbs import gibbs_sweeps
from mlncla.inference.mcsat import mcsat_iterations, walk_probability
from mlncla.inference.reference import gibbs_twin, mcsat_twin
from mlncla.inference.state import (
    kernel_arrays,
    new_state,
    recount,
    reset_requirements,
    seed_state,
)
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


HARD = """item = {I1, I2, I3}
A(item)
B(item)
C(item)
A(x) <=> B(x).
A(x) v C(x).
1.2 A(x)
-0.7 B(x) ^ C(x)
2.5 C(x) => !A(x)
"""


def _local_of(text: str, database: str, query: list[str]) -> LocalNetwork:
    mln = parse_mln(text)
    evidence = Evidence.from_databases(mln.signature, [parse_database(database)], query=query)
    network = ground(mln, evidence)
    components = find_components(network)
    return select_components(network, components, np.arange(components.count), network.mln.weights)


def _local() -> LocalNetwork:
    return _local_of(SMOKERS, FRIENDS, ["Smokes", "Cancer", "Die"])


def _start(local: LocalNetwork, seed: int):  # type: ignore[no-untyped-def]
    """Kernel state at a random world (blocks respected) and its random state."""
    rng = np.random.default_rng(seed)
    x = rng.integers(0, 2, local.n_variables).astype(np.int8)
    for b in range(local.n_blocks):
        members = local.block_variables[local.block_ptr[b] : local.block_ptr[b + 1]]
        x[members] = 0
        x[rng.choice(members)] = 1
    static = kernel_arrays(local)
    dynamic = new_state(static, seed_state(seed))
    dynamic.world[:] = x
    recount(static, dynamic)
    return static, dynamic, x, int(dynamic.rng[0])


@pytest.mark.parametrize("gibbs", [False, True])
@pytest.mark.parametrize(("model", "seed"), [("smokers", 0), ("smokers", 7), ("hard", 3)])
def test_mcsat_kernel_equals_pure_python_twin(model: str, seed: int, gibbs: bool) -> None:
    local = _local() if model == "smokers" else _local_of(HARD, "", ["A", "B", "C"])
    assert local.n_factors > 0 and (local.n_blocks > 0 or local.factor_hard.any())
    static, dynamic, x, rng_state = _start(local, seed)
    iterations, visits, temperature = 25, 9, 0.4
    states = np.zeros((iterations, local.n_variables), dtype=np.int8)
    log_odds = np.zeros((iterations, local.n_variables))
    failures = mcsat_iterations(
        static, dynamic, states, log_odds, visits, 0.5, temperature, 50, gibbs
    )
    twin_states, twin_log_odds, twin_failures, twin_moves = mcsat_twin(
        local,
        x,
        rng_state,
        iterations=iterations,
        visits=visits,
        p_walk=0.5,
        temperature=temperature,
        max_excursion=50,
        gibbs=gibbs,
    )
    np.testing.assert_array_equal(states, twin_states)
    np.testing.assert_allclose(log_odds, twin_log_odds, rtol=1e-9, atol=1e-9)
    assert failures == twin_failures
    assert tuple(int(m) for m in dynamic.moves) == twin_moves
    assert 0 < twin_moves[1] < twin_moves[0]  # some moves are refused, some accepted
    assert len(np.unique(states, axis=0)) > 2  # the chain moves


@pytest.mark.parametrize("seed", [1, 5])
def test_gibbs_kernel_equals_pure_python_twin(seed: int) -> None:
    local = _local()
    static, dynamic, x, rng_state = _start(local, seed)
    states = np.zeros((30, local.n_variables), dtype=np.int8)
    log_odds = np.zeros((30, local.n_variables))
    # both ways of evaluating a flip: read off the counts (a variable's occurrences in
    # distinct factors) and flip-and-undo (two of them in one factor: Smokes in <=>)
    factor_of = static.clause_factor[static.literal_clause[static.occurrence_literal]]
    owner = np.repeat(np.arange(local.n_variables), np.diff(static.occurrence_ptr))
    shared = np.zeros(local.n_variables, dtype=bool)
    shared[owner[1:][(owner[1:] == owner[:-1]) & (factor_of[1:] == factor_of[:-1])]] = True
    outside_blocks = static.variable_block < 0
    assert shared[outside_blocks].any() and not shared[outside_blocks].all()
    gibbs_sweeps(static, dynamic, states, log_odds)
    twin_states, twin_log_odds = gibbs_twin(local, x, rng_state, iterations=30)
    np.testing.assert_array_equal(states, twin_states)
    np.testing.assert_allclose(log_odds, twin_log_odds, rtol=1e-9, atol=1e-9)


def test_walk_probability_sums_to_one_over_the_proposals() -> None:
    # The WalkSAT proposal's distribution over variables, as the Metropolis correction
    # computes it, must be a distribution: summed over all variables it is 1.
    local = _local_of(HARD, "", ["A", "B", "C"])
    static, dynamic, _, _ = _start(local, 2)
    dynamic.requirement[:] = 1
    reset_requirements(static, dynamic)
    assert dynamic.counts[0] > 0
    total = sum(walk_probability(v, static, dynamic) for v in range(local.n_variables))
    assert total == pytest.approx(1.0, abs=1e-12)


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
