"""Variable elimination on exactly-one blocks (one variable of k values), against brute force.

An object with an unobserved weight (4 values) and size (3 values) and three affordances:
the marginals are summed over every world by hand in :func:`_brute_force`.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from mlncla.errors import BlockConstraintError, HardConstraintError
from mlncla.grounding import find_components, ground
from mlncla.inference import infer
from mlncla.inference.elimination import solve_elimination
from mlncla.inference.exact import solve_exact
from mlncla.inference.subnetwork import select_components
from mlncla.model import Evidence
from mlncla.syntax import parse_database, parse_mln

OBJECTS = """weight = {W1, W2, W3, W4}
size = {D1, D2, D3}
affordance = {Lift, Pour, Throw}
IsA(object, category)
HasWeight(object, weight!)
HasSize(object, size!)
HasAffordance(object, affordance)
"""
# weights: [weight][affordance], [size][affordance]; an affordance's unit weight
W_WEIGHT = np.array([[1.2, -0.4, 0.9], [0.3, 0.8, -1.1], [-0.7, 0.2, 0.5], [-1.5, -0.6, 0.1]])
W_SIZE = np.array([[0.6, -0.9, 1.4], [-0.2, 0.7, 0.0], [-1.3, 0.4, -0.8]])
UNIT = np.array([-0.5, 0.25, 0.0])
AFFORDANCES, WEIGHTS, SIZES = (
    ("Lift", "Pour", "Throw"),
    ("W1", "W2", "W3", "W4"),
    ("D1", "D2", "D3"),
)


def _object_model(extra: str = "") -> str:
    lines = [OBJECTS, "category = {Mug, Feather}"]
    for a, affordance in enumerate(AFFORDANCES):
        lines.append(f"{UNIT[a]} HasAffordance(o, {affordance})")
        for w, weight in enumerate(WEIGHTS):
            lines.append(
                f"{W_WEIGHT[w, a]} HasWeight(o, {weight}) => HasAffordance(o, {affordance})"
            )
        for s, size in enumerate(SIZES):
            lines.append(f"{W_SIZE[s, a]} HasSize(o, {size}) => HasAffordance(o, {affordance})")
    return "\n".join(lines) + "\n" + extra


def _brute_force(weights: list[int], sizes: list[int]) -> dict[str, float]:
    """Marginals of one object whose weight is one of ``weights`` and size one of
    ``sizes``, by summing over every world of its weight, size and affordances.

    The ground clauses are ``HasAffordance(M,a)`` (weight UNIT[a]) and, for every weight
    v and size s, ``!HasWeight(M,v) v HasAffordance(M,a)`` and the same with sizes.
    """
    z = 0.0
    totals: dict[str, float] = {}
    for w, s in itertools.product(weights, sizes):
        for bits in itertools.product((0, 1), repeat=len(AFFORDANCES)):
            score = 0.0
            for a, x in enumerate(bits):
                score += UNIT[a] * x
                score += sum(W_WEIGHT[v, a] * (v != w or x == 1) for v in range(len(WEIGHTS)))
                score += sum(W_SIZE[v, a] * (v != s or x == 1) for v in range(len(SIZES)))
            p = math.exp(score)
            z += p
            names = [f"HasWeight(M,{WEIGHTS[w]})", f"HasSize(M,{SIZES[s]})"]
            names += [f"HasAffordance(M,{AFFORDANCES[a]})" for a, x in enumerate(bits) if x]
            for name in names:
                totals[name] = totals.get(name, 0.0) + p
    return {name: total / z for name, total in totals.items()}


def _infer_object(db: str, extra: str = "") -> dict[str, float]:
    mln = parse_mln(_object_model(extra))
    evidence = Evidence.from_databases(
        mln.signature,
        [parse_database(db)],
        query=["HasAffordance"],
        open_world=["HasWeight", "HasSize"],
    )
    query = ["HasAffordance", "HasWeight", "HasSize"]
    # exact_max_atoms=0: every component by elimination, none by enumeration
    result = infer(mln, evidence, query=query, exact_max_atoms=0)
    assert result.diagnostics.eliminated_components == result.diagnostics.components
    assert result.exact.all()
    return result.marginals()


def _check(found: dict[str, float], expected: dict[str, float]) -> None:
    for name, p in found.items():
        assert p == pytest.approx(expected.get(name, 0.0), abs=1e-9), name


def test_one_block_unknown() -> None:
    found = _infer_object("IsA(M, Mug)\nHasSize(M, D2)\n")
    assert "HasSize(M,D2)" not in found  # given
    _check(found, _brute_force([0, 1, 2, 3], [1]))
    assert sum(found[f"HasWeight(M,{w})"] for w in WEIGHTS) == pytest.approx(1.0, abs=1e-12)


def test_two_blocks_unknown() -> None:
    found = _infer_object("IsA(M, Mug)\n")
    _check(found, _brute_force([0, 1, 2, 3], [0, 1, 2]))


def test_block_values_ruled_out_by_hard_formulas() -> None:
    hard = "IsA(o, Feather) => !HasWeight(o, W4).\nIsA(o, Feather) => !HasSize(o, D3).\n"
    found = _infer_object("IsA(M, Feather)\n", hard)
    assert found["HasWeight(M,W4)"] == 0.0 and found["HasSize(M,D3)"] == 0.0
    _check(found, _brute_force([0, 1, 2], [0, 1]))


def test_block_with_some_values_false_in_the_evidence() -> None:
    found = _infer_object("IsA(M, Mug)\n!HasWeight(M, W1)\n!HasWeight(M, W3)\n")
    _check(found, _brute_force([1, 3], [0, 1, 2]))


def test_block_violated_by_evidence_is_a_clear_error() -> None:
    with pytest.raises(BlockConstraintError, match=r"are both true.*marked '!' \(exactly one"):
        _infer_object("HasWeight(M, W1)\nHasWeight(M, W2)\n")
    no_value = "".join(f"!HasWeight(M, {w})\n" for w in WEIGHTS)
    with pytest.raises(HardConstraintError, match="no value of argument 2 of HasWeight is true"):
        _infer_object(no_value)
    every_value_ruled_out = "".join(f"IsA(o, Feather) => !HasWeight(o, {w}).\n" for w in WEIGHTS)
    with pytest.raises(HardConstraintError, match="the hard formulas cannot all be true") as info:
        _infer_object("IsA(M, Feather)\n", every_value_ruled_out)
    assert "IsA(o, Feather) => !HasWeight(o, W1)" in str(info.value)


def test_block_in_no_factor_is_uniform() -> None:
    mln = parse_mln("t = {T1}\nf = {F1, F2, F3}\nOutcome(t, f!)\n")
    result = infer(mln, query=["Outcome"], exact_max_atoms=0)
    assert result.diagnostics.eliminated_components == 1
    np.testing.assert_allclose(result.probabilities, 1 / 3, atol=1e-15)


def test_same_structure_components_batched_or_not_give_the_same_answer() -> None:
    db = "".join(f"IsA(M{i}, Mug)\n" for i in range(9)) + "HasSize(M3, D1)\n!HasWeight(M5, W2)\n"
    mln = parse_mln(_object_model())
    evidence = Evidence.from_databases(
        mln.signature,
        [parse_database(db)],
        query=["HasAffordance"],
        open_world=["HasWeight", "HasSize"],
    )
    network = ground(mln, evidence)
    components = find_components(network)
    local = select_components(network, components, np.arange(components.count), network.mln.weights)
    together = solve_elimination(local, 1 << 22)
    # a budget this small splits the batch of same-structure components into many
    apart = solve_elimination(local, int(together.total_table.max()) // 4 + 24)
    assert apart.solved.all()
    np.testing.assert_allclose(apart.marginals, together.marginals, atol=1e-12)
    np.testing.assert_allclose(apart.marginals, solve_exact(local).marginals, atol=1e-9)
