"""MC-SAT against exact enumeration where single-flip samplers cannot move.

Each model's slice solution sets are not connected by single flips (hard ``A <=> B``:
(0, 0) and (1, 1); hard exactly-one by clauses: (1, 0) and (0, 1); a weight-8
equivalence), so a sampler passes only if its SampleSAT step really crosses between them.
Tolerance: 4 standard errors, sqrt(p (1 - p) / n_eff) with n_eff from the chains, plus
0.01 -- as for every sampler in the conformance suite.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from mlncla.grounding import find_components, ground
from mlncla.grounding.reference import enumerate_marginals
from mlncla.inference import infer
from mlncla.inference.algorithms import SamplerOptions, run_gibbs, run_mcsat
from mlncla.inference.exact import solve_exact
from mlncla.inference.subnetwork import LocalNetwork, select_components
from mlncla.model import Evidence
from mlncla.syntax import parse_database, parse_mln
from tests.random_models import evidence_text, model_text

DOMAIN = "item = {I1, I2, I3, I4}\nA(item)\nB(item)\nC(item)\n"
MODELS = {
    "hard_equivalence": DOMAIN + "A(x) <=> B(x).\n1.5 A(x)\n-0.4 B(x) ^ C(x)\n0.8 C(x)\n",
    "hard_exactly_one": DOMAIN + "A(x) v B(x).\n!A(x) v !B(x).\n0.7 A(x)\n1.1 B(x) => C(x)\n",
    "heavy_equivalence": DOMAIN + "8 A(x) <=> B(x)\n-1.2 A(x)\n0.9 B(x) v C(x)\n",
    # an exactly-one block tied to A by a hard equivalence: swaps and flips together
    "block_and_hard": DOMAIN
    + "face = {F1, F2, F3}\nRoll(item, face!)\nRoll(x, F1) <=> A(x).\n"
    + "0.6 Roll(x, F2) ^ B(x)\n1.3 A(x) v B(x)\n-0.5 Roll(x, F3) ^ C(x)\n",
}
QUERY = ["A", "B", "C"]


def _local(text: str) -> LocalNetwork:
    mln = parse_mln(text)
    query = [*QUERY, "Roll"] if "Roll" in text else QUERY
    evidence = Evidence.from_databases(mln.signature, [parse_database("")], query=query)
    network = ground(mln, evidence)
    components = find_components(network)
    return select_components(network, components, np.arange(components.count), network.mln.weights)


def _assert_within_standard_error(estimate, exact, n_eff) -> None:  # type: ignore[no-untyped-def]
    tolerance = 4 * np.sqrt(exact * (1 - exact) / n_eff) + 0.01
    assert np.all(np.abs(estimate - exact) <= tolerance), (estimate, exact, tolerance)


@pytest.mark.parametrize("gibbs_sweep", [False, True])
@pytest.mark.parametrize("model", sorted(MODELS))
def test_mcsat_matches_exact_on_disconnected_solution_sets(model: str, gibbs_sweep: bool) -> None:
    local = _local(MODELS[model])
    exact = solve_exact(local).marginals
    options = SamplerOptions(
        samples=2000, burn_in=100, seed=5, chains=2, keep_chain=False, gibbs_sweep=gibbs_sweep
    )
    solution = run_mcsat(local, options)
    _assert_within_standard_error(solution.marginals, exact, solution.effective_samples)
    assert solution.failures == 0
    assert solution.rhat is not None and np.all(solution.rhat < 1.1)


def test_gibbs_alone_cannot_cross_a_hard_equivalence() -> None:
    # Why MC-SAT is needed: from (0, 0) a single flip breaks the hard formula, so Gibbs
    # never reaches (1, 1); its chains stay where they start and disagree.
    local = _local(MODELS["hard_equivalence"])
    solution = run_gibbs(local, SamplerOptions(samples=400, burn_in=10, seed=1, chains=4))
    assert solution.rhat is not None and solution.rhat.max() > 1.1


@pytest.mark.parametrize("model", sorted(MODELS))
def test_infer_mcsat_matches_exact(model: str) -> None:
    mln = parse_mln(MODELS[model])
    exact = infer(mln, query=QUERY, method="exact").probabilities
    result = infer(mln, query=QUERY, method="mcsat", samples=2000, seed=9)
    _assert_within_standard_error(result.probabilities, exact, result.diagnostics.effective_samples)
    assert not result.diagnostics.warnings
    assert result.diagnostics.chains == 4


def test_auto_sends_near_deterministic_components_to_mcsat() -> None:
    soft = DOMAIN + "1 A(x) <=> B(x)\n0.5 A(x) ^ C(x)\n0.3 B(I1) v B(I2) v B(I3) v B(I4) v A(I1)\n"
    # a heavy weight on a single atom is a field, not a coupling: Gibbs samples it exactly
    field = soft + "8 A(I1)\n"
    cases = ((soft, "gibbs"), (field, "gibbs"), (MODELS["hard_equivalence"], "mcsat"))
    for text, expected in cases:
        mln = parse_mln(text)
        result = infer(mln, query=QUERY, exact_max_atoms=0, exact_max_table=0, samples=200, seed=1)
        assert set(result.diagnostics.samplers) == {expected}, text


def test_same_seed_same_output_and_different_seeds_differ() -> None:
    mln = parse_mln(MODELS["heavy_equivalence"])
    runs = [
        infer(mln, query=QUERY, method="mcsat", samples=200, seed=seed).probabilities
        for seed in (4, 4, 5)
    ]
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])


def test_bad_sampler_options_raise() -> None:
    from mlncla.options import OptionError

    with pytest.raises(OptionError, match=r"p_walk must be a number in \[0.0, 1.0\), got 1.0"):
        SamplerOptions(p_walk=1.0)
    with pytest.raises(OptionError, match="chains must be an integer >= 1"):
        SamplerOptions(chains=0)
    with pytest.raises(OptionError, match=r"temperature must be a number > 0\.0 or None"):
        SamplerOptions(temperature=0.0)
    with pytest.raises(OptionError, match=r"chains must be an integer in 1\.\.64, got 0"):
        infer(parse_mln(MODELS["hard_equivalence"]), query=QUERY, chains=0)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(model=model_text(allow_hard=True), db=evidence_text(max_unknown=8))
def test_mcsat_matches_brute_force_on_random_models(model: str, db: str) -> None:
    mln = parse_mln(model)
    query = ["P", "Q", "R", "S"]
    evidence = Evidence.from_databases(mln.signature, [parse_database(db)], query=query)
    try:
        expected = enumerate_marginals(mln, evidence)
    except ValueError:  # the hard formulas admit no world
        return
    result = infer(mln, evidence, query=query, method="mcsat", samples=2000, seed=3)
    exact = np.array([expected[name] for name in result.names()])
    _assert_within_standard_error(result.probabilities, exact, result.diagnostics.effective_samples)


def test_progress_runs_once_over_every_sampled_group() -> None:
    # one component is near-deterministic (MC-SAT), the other is not (Gibbs)
    text = DOMAIN + "A(I1) <=> B(I1).\n0.5 A(I1) ^ C(I1)\n0.7 A(I2) v B(I2) v C(I2)\n"
    calls: list[tuple[int, int]] = []
    result = infer(
        parse_mln(text),
        query=QUERY,
        exact_max_atoms=0,
        exact_max_table=0,
        samples=100,
        burn_in=10,
        seed=2,
        progress=lambda done, total: calls.append((done, total)),
    )
    assert set(result.diagnostics.samplers) == {"gibbs", "mcsat"}
    done = [d for d, _ in calls]
    assert done == sorted(done)
    assert calls[-1][0] == calls[-1][1] == 2 * 4 * (10 + 25)
