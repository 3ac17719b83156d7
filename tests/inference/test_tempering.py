"""Parallel tempering against exact enumeration, and auto's use of it.

Tolerances: 4 sqrt(p (1 - p) / n_eff) + 0.01 per atom, n_eff the sampler's own batch-means
effective sample size (as for the other samplers in test_conformance).
"""

from __future__ import annotations

import numpy as np
import pytest

from mlncla.grounding import find_components, ground
from mlncla.inference import infer
from mlncla.inference.algorithms import SamplerOptions
from mlncla.inference.convergence import RHAT_LIMIT
from mlncla.inference.state import kernel_arrays, new_state, recount, seed_state
from mlncla.inference.subnetwork import select_components
from mlncla.inference.tempering import place_ladder, replicate, tempered_gibbs
from mlncla.model import Evidence
from mlncla.syntax import parse_database, parse_mln
from tests.inference.large_weights import friends_smokers

# Two clusters of 6 atoms, every ordered pair tied by a weight-6 implication, with opposite
# pulls from their fields: a single-site Gibbs flip against 5 such clauses is taken with
# probability about e^-30, so plain chains stay in the all-true or all-false state they
# start near; the exact marginals are moderate.
COUPLED = """t = {A1, A2, A3, A4, A5, A6}
P(t)
Q(t)
6 !P(x) v P(y)
6 !Q(x) v Q(y)
0.4 P(x)
-0.3 Q(x)
1.5 P(x) ^ Q(x)
"""
# the same with a hard formula and evidence (tempered MC-SAT: hard stays hard)
HARD = COUPLED + "P(A1) => Q(A2).\n"


def _within_standard_error(result, exact) -> None:  # type: ignore[no-untyped-def]
    reference = exact.marginals()
    n_eff = result.diagnostics.effective_samples
    for atom, estimate, n in zip(result.names(), result.probabilities, n_eff, strict=True):
        p = reference[atom]
        assert abs(estimate - p) <= 4 * np.sqrt(p * (1 - p) / n) + 0.01, (atom, estimate, p, n)


@pytest.mark.parametrize(("text", "db"), [(COUPLED, ""), (HARD, "Q(A3)\n!P(A6)\n")])
def test_tempering_matches_enumeration_where_gibbs_sticks(text: str, db: str) -> None:
    mln = parse_mln(text)
    evidence = Evidence.from_databases(mln.signature, [parse_database(db)], query=["P", "Q"])
    exact = infer(mln, evidence, query=["P", "Q"], method="exact")
    tempered = infer(mln, evidence, query=["P", "Q"], method="tempering", samples=2000, seed=5)
    assert not tempered.exact.any()
    _within_standard_error(tempered, exact)
    d = tempered.diagnostics
    assert d.tempered_components == d.sampled_components >= 1
    assert d.temperatures > 2 and d.swap_acceptance is not None and d.swap_acceptance > 0.05
    assert float(np.nanmax(d.rhat)) <= RHAT_LIMIT and not d.warnings
    # the plain sampler's chains disagree there (what auto reacts to)
    stuck = infer(mln, evidence, query=["P", "Q"], method="gibbs", samples=400, seed=5)
    assert float(np.nanmax(stuck.diagnostics.rhat)) > RHAT_LIMIT


def test_auto_tempers_near_deterministic_couplings_and_reports_it() -> None:
    mln = parse_mln(COUPLED)
    result = infer(mln, query=["P", "Q"], exact_max_atoms=0, exact_max_table=0, seed=2)
    d = result.diagnostics
    assert d.samplers == {"tempering": 1} and d.tempered_components == 1
    assert d.retempered_components == 0
    # a dense cluster: on the short ladder the chains stay where they start, so auto
    # tempers it again with the whole ladder (counted once as tempered)
    assert d.whole_ladder_components == 1
    summary = d.to_json()
    assert summary["temperatures"] == d.temperatures > 2
    assert 0.05 < summary["swap_acceptance"] <= 1  # type: ignore[operator]
    _within_standard_error(result, infer(mln, query=["P", "Q"]))


def test_auto_tempers_a_sparse_coupled_network_on_the_short_ladder() -> None:
    # friends & smokers with couplings 9 / 6.6 (unit -3 on Cancer) on 80 people: the large
    # component's exact answer by elimination (treewidth 8) is the reference
    mln, evidence = friends_smokers(80, seed=0)
    exact = infer(mln, evidence, query=["Smokes", "Cancer"])
    assert exact.exact.all()
    result = infer(
        mln, evidence, query=["Smokes", "Cancer"], exact_max_atoms=0, exact_max_table=0, seed=3
    )
    d = result.diagnostics
    assert d.samplers.get("tempering", 0) >= 1 and d.whole_ladder_components == 0
    assert float(np.nanmax(d.rhat)) <= RHAT_LIMIT and not d.warnings
    _within_standard_error(result, exact)


def test_auto_tempers_longer_a_component_whose_chains_disagree_on_the_whole_ladder() -> None:
    # friends & smokers on 60 people (graph seed 0): an 82-atom component, exact by
    # elimination; sampled instead, 2 chains x 300 rounds on the whole ladder disagree
    # (seed 4: split R-hat 4.1, 0.6 off); auto tempers it again, 4 times longer
    mln, evidence = friends_smokers(60, seed=0)
    exact = infer(mln, evidence, query=["Smokes", "Cancer"])
    assert exact.exact.all()
    sampled = {"exact_max_atoms": 10, "exact_max_table": 16}
    result = infer(mln, evidence, query=["Smokes", "Cancer"], seed=4, **sampled)
    d = result.diagnostics
    assert d.whole_ladder_components == 1 and d.lengthened_components == 1
    assert d.to_json()["lengthened_components"] == 1
    assert float(np.nanmax(d.rhat)) <= RHAT_LIMIT and not d.warnings
    _within_standard_error(result, exact)
    # --method tempering runs the budget it is given: not lengthened, and says so
    forced = infer(mln, evidence, query=["Smokes", "Cancer"], method="tempering", seed=4)
    assert forced.diagnostics.lengthened_components == 0
    assert any("not converged" in w for w in forced.diagnostics.warnings)


def test_auto_tempers_a_gibbs_component_whose_chains_disagree() -> None:
    # weight-4 couplings: below the near-deterministic threshold, so auto tries Gibbs first
    # (5 x 4 = 20 against a flip: it sticks), sees split-R-hat above the limit, and tempers
    text = COUPLED.replace("6 !", "4 !")
    mln = parse_mln(text)
    result = infer(mln, query=["P", "Q"], exact_max_atoms=0, exact_max_table=0, seed=3)
    d = result.diagnostics
    assert d.retempered_components >= 1 and d.samplers.get("tempering") == d.retempered_components
    assert sum(d.samplers.values()) == 1
    assert float(np.nanmax(d.rhat)) <= RHAT_LIMIT
    _within_standard_error(result, infer(mln, query=["P", "Q"]))


def test_replicated_network_scores_each_copy_as_the_original() -> None:
    mln = parse_mln(HARD)
    network = ground(mln, Evidence.from_databases(mln.signature, [], query=["P", "Q"]))
    components = find_components(network)
    local = select_components(network, components, np.arange(components.count), mln.weights)
    copies = replicate(local, 3)
    assert copies.n_variables == 3 * local.n_variables and copies.n_factors == 3 * local.n_factors
    rng = np.random.default_rng(0)
    worlds = rng.integers(0, 2, size=(3, local.n_variables)).astype(np.int8)
    arrays = kernel_arrays(copies)
    state = new_state(arrays, seed_state(0))
    state.world[:] = worlds.reshape(-1)
    recount(arrays, state)
    one = kernel_arrays(local)
    total_score = total_hard = 0.0
    for world in worlds:  # the naive twin: each copy on its own
        d = new_state(one, seed_state(0))
        d.world[:] = world
        recount(one, d)
        total_score += d.score[0]
        total_hard += d.counts[1]
    assert state.score[0] == pytest.approx(total_score, abs=1e-9)
    assert state.counts[1] == total_hard


def test_the_ladder_spreads_levels_where_the_score_varies() -> None:
    betas = np.array([1.0, 0.5, 0.1])
    flat = place_ladder(betas, np.array([1.0, 1.0, 1.0]))
    steep = place_ladder(betas, np.array([40.0, 1.0, 1.0]))
    assert flat[0] == steep[0] == 1.0 and flat[-1] == steep[-1] == 0.1
    assert len(steep) > len(flat)
    # most of steep's levels sit between 1 and 0.5, where the score varies most
    assert (steep > 0.5).sum() > len(steep) / 2


def test_tempering_adapts_swap_rates_toward_the_target() -> None:
    mln = parse_mln(COUPLED)
    network = ground(mln, Evidence.from_databases(mln.signature, [], query=["P", "Q"]))
    components = find_components(network)
    local = select_components(network, components, np.arange(components.count), mln.weights)
    options = SamplerOptions(samples=1000, burn_in=200, chains=2, seed=4, keep_chain=False)
    report = tempered_gibbs(local, options).tempering
    assert report is not None and report.levels == len(report.betas)
    assert report.betas[0] == 1.0 and all(np.diff(report.betas) < 0)
    # the target is 0.3 per pair (on 12 atoms the scores are far from normal, and the
    # placement overshoots it: 0.45-0.9 here); no pair is a bottleneck
    rates = np.array(report.swap_acceptance)
    assert 0.2 <= rates.mean() <= 0.9 and rates.min() >= 0.1, rates
