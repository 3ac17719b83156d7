"""The large-weight friends & smokers reproducer, small enough for the suite.

With weights 9 / 6.6 / 6.6 / -3 the old MC-SAT (a lazy single-flip walk per slice) froze
whole clusters of friends into its first state: mean absolute error about 0.3 here, many
marginals at exactly 1.0. The reference is a long multi-chain Gibbs run from random
starts on the components too large to enumerate, trusted only if its own chains agree
(split-R-hat), and exact enumeration on the others (where Gibbs itself can stick: a
person with a smoking and a non-smoking friend); the samplers under test get the default
100 burn-in + 1000 samples. ``benchmarks/bench_mcsat.py`` runs N = 100.
"""

from __future__ import annotations

import numpy as np
import pytest

from mlncla.grounding import find_components, ground
from mlncla.inference import explain, infer
from mlncla.inference.algorithms import SamplerOptions, run_gibbs
from mlncla.inference.exact import solve_exact
from mlncla.inference.subnetwork import select_components
from tests.inference.large_weights import friends_smokers

PEOPLE = 30
# A graph on which the reference's chains agree. On some random graphs (seed 0 among
# them) a cluster of unobserved friends sits between observed smokers and non-smokers
# with nearly balanced pulls: its all-smoking and all-not states are separated by
# barriers of several heavy clauses, and no single-site or slice sampler (Gibbs, MC-SAT,
# Alchemy's) mixes between them within reach; there the samplers' split-R-hat warning
# is the honest answer, and benchmarks/bench_mcsat.py reports how often it is given.
GRAPH_SEED = 1
QUERY = ["Smokes", "Cancer"]


@pytest.fixture(scope="module")
def model_and_reference():  # type: ignore[no-untyped-def]
    mln, evidence = friends_smokers(PEOPLE, seed=GRAPH_SEED)
    network = ground(mln, evidence)
    components = find_components(network)
    small = components.sizes <= 20
    by_variable = np.full(len(components.variables), np.nan)
    exact = select_components(network, components, np.flatnonzero(small), network.mln.weights)
    by_variable[exact.variables] = solve_exact(exact).marginals
    large = select_components(network, components, np.flatnonzero(~small), network.mln.weights)
    assert large.n_variables > 20
    options = SamplerOptions(samples=8 * 5000, burn_in=1000, seed=77, chains=8, keep_chain=False)
    reference = run_gibbs(large, options)
    assert reference.rhat is not None and reference.rhat.max() < 1.05
    by_variable[large.variables] = reference.marginals
    return mln, evidence, by_variable


@pytest.mark.parametrize("method", ["auto", "mcsat"])
def test_within_0_02_of_a_long_gibbs_reference(model_and_reference, method: str) -> None:  # type: ignore[no-untyped-def]
    mln, evidence, by_variable = model_and_reference
    # (exact_max_table=0: the sampled path of auto, not the elimination that solves it)
    result = infer(mln, evidence, query=QUERY, method=method, seed=3, exact_max_table=0)
    reference = by_variable[result.components.variable_of(result.atoms)]
    error = np.abs(result.probabilities - reference)
    assert error.mean() <= 0.02, (method, error.mean())
    assert result.diagnostics.sampled_components >= 1


def test_no_finite_log_odds_is_shown_as_certainty(model_and_reference) -> None:  # type: ignore[no-untyped-def]
    mln, evidence, _ = model_and_reference
    result = infer(mln, evidence, query=QUERY, method="mcsat", seed=3)
    assert result.log_odds is not None
    assert np.all(np.isfinite(result.log_odds))  # no hard formula: nothing is certain
    shown = result.displayed_probabilities()
    assert np.all((shown > 0) & (shown < 1))
    printed = [line.rsplit(" ", 1)[1] for line in result.format_result().splitlines()]
    assert "1" not in printed and "0" not in printed
    # the probability agrees with the log-odds wherever float64 can tell them apart
    np.testing.assert_allclose(
        result.probabilities, 1 / (1 + np.exp(-result.log_odds)), rtol=1e-9, atol=1e-15
    )


def test_explanation_reports_finite_log_odds_and_the_terms_sum(model_and_reference) -> None:  # type: ignore[no-untyped-def]
    mln, evidence, _ = model_and_reference
    result = infer(mln, evidence, query=QUERY, method="mcsat", seed=3)
    component = result.components.component_of_variable[result.components.variable_of(result.atoms)]
    in_largest = np.flatnonzero(component == np.argmax(result.components.sizes))
    atom = result.names()[int(in_largest[np.argmax(result.probabilities[in_largest])])]
    explanation = explain(result, atom)
    assert np.isfinite(explanation.log_odds)
    text = explanation.format()
    assert "inf" not in text.splitlines()[0]
    assert "P = 1.0000" not in text and "the terms below sum to" in text
