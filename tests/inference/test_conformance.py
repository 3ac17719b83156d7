"""Golden cases: exact methods to 1e-9; samplers within 4 sqrt(p(1-p)/n_eff) + 0.01."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mlncla.errors import HardConstraintError
from mlncla.grounding.reference import enumerate_worlds
from mlncla.inference import infer
from mlncla.syntax import load_evidence, load_mln
from tests.conftest import conformance_cases

CASES = [c for c in conformance_cases() if "query" in json.loads((c / "expected.json").read_text())]
MARGINAL_CASES = [c for c in CASES if "marginals" in json.loads((c / "expected.json").read_text())]


def _load(case: Path):  # type: ignore[no-untyped-def]
    expected = json.loads((case / "expected.json").read_text())
    mln = load_mln(case / "model.mln")
    evidence = load_evidence(mln, sorted(case.glob("*.db")), query=expected["query"])
    return mln, evidence, expected


# exact_max_atoms=0: every component by variable elimination instead of enumeration
@pytest.mark.parametrize(("method", "exact_max_atoms"), [("auto", 20), ("exact", 20), ("exact", 0)])
@pytest.mark.parametrize("case", MARGINAL_CASES, ids=[c.name for c in MARGINAL_CASES])
def test_exact_methods_match_to_1e_9(case: Path, method: str, exact_max_atoms: int) -> None:
    mln, evidence, expected = _load(case)
    result = infer(
        mln, evidence, query=expected["query"], method=method, exact_max_atoms=exact_max_atoms
    )
    marginals = result.marginals()
    assert set(marginals) == set(expected["marginals"])
    for atom, p in expected["marginals"].items():
        assert abs(marginals[atom] - p) <= 1e-9, atom
    assert result.exact.all()


@pytest.mark.parametrize("method", ["mcsat", "gibbs", "tempering"])
@pytest.mark.parametrize("case", MARGINAL_CASES, ids=[c.name for c in MARGINAL_CASES])
def test_samplers_within_their_standard_error(case: Path, method: str) -> None:
    mln, evidence, expected = _load(case)
    result = infer(mln, evidence, query=expected["query"], method=method, samples=3000, seed=11)
    assert not result.exact.any()
    n_eff = result.diagnostics.effective_samples
    for atom, estimate, n in zip(result.names(), result.probabilities, n_eff, strict=True):
        p = expected["marginals"][atom]
        tolerance = 4 * np.sqrt(p * (1 - p) / n) + 0.01
        assert abs(estimate - p) <= tolerance, (atom, estimate, p, n)


# enumeration, max-product elimination, MaxWalkSAT
@pytest.mark.parametrize(
    ("exact_max_atoms", "exact_max_table"),
    [(20, 1 << 22), (0, 1 << 22), (0, 0)],
    ids=["enumeration", "elimination", "maxwalksat"],
)
@pytest.mark.parametrize("case", MARGINAL_CASES, ids=[c.name for c in MARGINAL_CASES])
def test_map_is_optimal_and_satisfies_hard_formulas(
    case: Path, exact_max_atoms: int, exact_max_table: int
) -> None:
    mln, evidence, expected = _load(case)
    result = infer(
        mln,
        evidence,
        query=expected["query"],
        method="map",
        seed=3,
        exact_max_atoms=exact_max_atoms,
        exact_max_table=exact_max_table,
    )
    assert result.state is not None
    worlds = enumerate_worlds(mln, evidence)
    best = max(score for _, score in worlds)
    chosen = dict(zip(result.atoms.tolist(), result.state.tolist(), strict=True))
    matching = [
        score for truth, score in worlds if all(truth[a] == bool(v) for a, v in chosen.items())
    ]
    assert matching, "the MAP state violates a hard formula or a block"
    assert max(matching) == pytest.approx(best, abs=1e-12)
    assert result.diagnostics.unsatisfied_hard == 0


@pytest.mark.parametrize("method", ["auto", "mcsat", "gibbs", "map"])
def test_hard_violated_case_raises(method: str) -> None:
    case = next(c for c in CASES if c.name == "hard_violated")
    mln = load_mln(case / "model.mln")
    with pytest.raises(HardConstraintError, match="evidence violates the hard formula"):
        evidence = load_evidence(mln, [case / "evidence.db"], query=["S"])
        infer(mln, evidence, query=["S"], method=method)


def test_explanation_lists_each_formula_of_a_merged_factor() -> None:
    # The two formulas ground to the same clause; inference merges it (weight 1.5), the
    # explanation still names both, with their own weights.
    from mlncla.inference import explain, infer
    from mlncla.syntax import parse_mln

    mln = parse_mln("c = {C1}\nA(c)\nB(c)\n1 A(x) v B(x)\n0.5 B(x) v A(x)\n")
    result = infer(mln, query=["A", "B"])
    assert result.network.factor_count == 1
    terms = explain(result, "A(C1)").terms
    assert sorted(t.weight for t in terms) == [0.5, 1.0]
