"""Discriminative structure learning: + templates scored by held-out CLL of the query."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.sparse import csr_matrix
from scipy.sparse import random as sparse_random

from mlncla.learning import learn_weights
from mlncla.model import MLN
from mlncla.numeric import softplus
from mlncla.structure import StructureError, learn_structure
from mlncla.structure.clauses import Clause
from mlncla.structure.held_out import newton
from mlncla.syntax import load_mln, parse_database, parse_mln

OBJECTS = 12
FRUIT = """colour = {Red, Green, Yellow}
HasColour(object, colour)
Ripe(object)
"""


def _fruit(rng: np.random.Generator, count: int) -> str:
    """Red and yellow fruit are ripe (a few exceptions), green ones not."""
    lines = []
    for k in range(count):
        colour = ("Red", "Green", "Yellow")[k % 3]
        ripe = (colour != "Green") != (rng.random() < 0.1)
        lines += [f"HasColour(F{k}, {colour})", f"{'' if ripe else '!'}Ripe(F{k})"]
    return "\n".join(lines) + "\n"


def test_newton_matches_a_general_optimizer() -> None:
    rng = np.random.default_rng(3)
    matrix = csr_matrix(sparse_random(40, 60, density=0.1, random_state=rng) * 3)
    weight = rng.uniform(0.5, 1.5, 40)
    offset = rng.normal(size=40)
    stdev = 2.0

    def negative(x: np.ndarray) -> float:
        return float(np.dot(weight, softplus(offset + matrix @ x)) + x @ x / (2 * stdev**2))

    x, value = newton(matrix, weight, offset, np.zeros(60), stdev)
    reference = minimize(negative, np.zeros(60), method="BFGS", options={"gtol": 1e-10})
    assert value == pytest.approx(-reference.fun, abs=1e-9)
    np.testing.assert_allclose(x, reference.x, atol=1e-5)


def test_a_colour_template_is_learned_with_the_weight_learners_weights() -> None:
    mln = parse_mln(FRUIT)
    data = parse_database(_fruit(np.random.default_rng(0), 30))
    result = learn_structure(mln, [data], query=["Ripe"], discriminative=True)
    assert [c.formula for c in result.clauses] == ["!HasColour(o, +c) v Ripe(o)"]
    assert result.clauses[0].formulas == 3 and result.clauses[0].gain > 0
    assert result.score == pytest.approx(result.initial_score + result.clauses[0].gain)
    # The final weights are the discriminative weight learner's (exact CLL, stdev 2).
    relearned = learn_weights(
        result.mln, [data], method="discriminative", query=["Ripe"], prior_mean="zero"
    )
    np.testing.assert_allclose(result.mln.weights, relearned.mln.weights, atol=1e-4)
    bindings = [f.binding for f in result.mln.formulas]
    weights = dict(zip(bindings, result.mln.weights, strict=True))
    assert weights[(("c", "Green"),)] < weights[(("c", "Red"),)]


def test_no_clause_links_two_query_atoms(zhu2014: Path) -> None:
    bare = load_mln(zhu2014 / "affordance.mln")
    mln = MLN.from_templates(bare.signature, [])
    blocks = (zhu2014 / "train.db").read_text().split("\n\n")[1 : OBJECTS + 1]
    data = parse_database("\n\n".join(blocks) + "\n")
    options = {"predicates": ["IsA", "HasAffordance"], "query": ["HasAffordance"]}

    def query_literals(formula: str) -> list[int]:
        return [
            sum(lit.predicate == "HasAffordance" for lit in c.literals)
            for t in parse_mln(bare_text(bare) + formula + "\n").templates
            if (c := Clause.from_formula(t.formula)) is not None
        ]

    generative = learn_structure(mln, [data], max_literals=2, **options)
    assert any(query_literals(c.formula) == [2] for c in generative.clauses)
    first = learn_structure(mln, [data], discriminative=True, max_literals=2, **options)
    assert first.clauses
    assert all(query_literals(c.formula) == [1] for c in first.clauses)
    second = learn_structure(mln, [data], discriminative=True, max_literals=2, **options)
    assert first.clauses == second.clauses
    assert np.array_equal(first.mln.weights, second.mln.weights)


def bare_text(mln: MLN) -> str:
    lines = [
        f"{d.name} = {{{', '.join(d.constants)}}}" for d in mln.signature.domains if d.declared
    ]
    lines += [f"{p.name}({', '.join(p.domains)})" for p in mln.signature.predicates]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(
    ("model", "options", "message"),
    [
        (FRUIT, {}, r"discriminative structure learning needs query predicates"),
        (
            FRUIT + "Ripe(x) => Ripe(x)\n",
            {"query": ["Ripe"]},
            r"formula 'Ripe\(x\) => Ripe\(x\)' has 2 literals of query predicates",
        ),
        (
            FRUIT,
            {"query": ["Ripe"], "folds": 40},
            r"held-out scoring needs at least 40 groups of query atoms .* has 30",
        ),
    ],
)
def test_bad_discriminative_input(model: str, options: dict[str, object], message: str) -> None:
    data = parse_database(_fruit(np.random.default_rng(0), 30))
    with pytest.raises(StructureError, match=message) as raised:
        learn_structure(parse_mln(model), [data], discriminative=True, **options)
    assert raised.value.hint


def test_the_query_rows_cll_is_the_exact_conditional_likelihood() -> None:
    from mlncla.learning.cll import conditional_likelihood
    from mlncla.learning.data import training_worlds
    from mlncla.structure.scoring import PllState

    model = FRUIT + "HasColour(o, +c) => Ripe(o)\n!HasColour(o, c) v !HasColour(o, c2) v Ripe(o)\n"
    mln = parse_mln(model + "Ripe(o)\n")
    worlds = training_worlds(mln, [parse_database(_fruit(np.random.default_rng(1), 12))])
    expanded = mln.with_signature(worlds[0].signature)
    free = np.ones(len(expanded), dtype=bool)
    state, _ = PllState.from_worlds(expanded, worlds, ["Ripe"], free=free, weighting="none")
    exact = conditional_likelihood(expanded, worlds, ["Ripe"])
    for weights in np.random.default_rng(2).normal(size=(3, len(expanded))):
        z = state.delta @ weights
        value, _ = exact.value_and_gradient(weights)
        assert -float(np.sum(softplus(z))) == pytest.approx(value, rel=1e-12, abs=1e-12)
