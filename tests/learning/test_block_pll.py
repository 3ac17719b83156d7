"""Learning with '!' blocks (Alchemy's learnwts semantics) against brute force."""

from __future__ import annotations

import numpy as np
import pytest

from mlncla.errors import HardConstraintError, MlnclaError
from mlncla.grounding.reference import enumerate_worlds
from mlncla.learning import learn_weights
from mlncla.learning.cll import ConditionalLikelihood
from mlncla.learning.data import hide, training_worlds
from mlncla.learning.objective import Penalized
from mlncla.learning.pll import PseudoLikelihood
from mlncla.model import Evidence
from mlncla.syntax import parse_database, parse_mln
from tests.learning.test_objectives import _check_derivatives, _score

MODEL = """
shape = {Round, Square, Flat}
Shape(object, shape!)
Color(object, color)
Aff(object, action)
Shape(o, +s) => Aff(o, +a)
Color(o, +c) => Aff(o, +a)
Shape(o, +s)
"""
WORLD = """
Shape(Ball, Round)
Color(Ball, Red)
Aff(Ball, Throw)
Shape(Box, Square)
Color(Box, Blue)
Aff(Box, Roll)
Shape(Cup, Flat)
Color(Cup, Red)
"""


def _setup(seed: int, model: str = MODEL):  # type: ignore[no-untyped-def]
    mln = parse_mln(model)
    world = training_worlds(mln, [parse_database(WORLD)])[0]
    mln = mln.with_signature(world.signature)
    return mln.with_weights(np.random.default_rng(seed).normal(0, 1.5, len(mln))), world


def _blocks(world: Evidence) -> list[list[int]]:
    index = world.index
    groups: dict[str, list[int]] = {}
    for a in index.span_of("Shape"):
        groups.setdefault(index.atom(a)[1][0], []).append(a)
    return list(groups.values())


def _brute_force(mln, world: Evidence, weighted: bool) -> float:  # type: ignore[no-untyped-def]
    """Plain atoms: log P(x_l | rest) by flipping; a block: log P(its value | rest) over
    its k values; each weighted by its atoms' 1 / N_p (Alchemy's per-predicate mean)."""
    truth = {a: bool(world.values[a] == 1) for a in range(world.index.size)}
    base = _score(mln, world, truth)
    index = world.index
    total = 0.0
    blocks = _blocks(world)
    in_block = {a for b in blocks for a in b}
    for a in range(index.size):
        if a in in_block:
            continue
        flipped = dict(truth)
        flipped[a] = not truth[a]
        weight = 1.0 / index.count(index.atom(a)[0]) if weighted else 1.0
        total += weight * (base - np.logaddexp(base, _score(mln, world, flipped)))
    for block in blocks:
        scores = []
        for chosen in block:
            moved = dict(truth)
            moved.update({a: a == chosen for a in block})
            scores.append(_score(mln, world, moved))
        weight = len(block) / index.count("Shape") if weighted else len(block)
        total += weight * (base - np.logaddexp.reduce(scores))
    return total


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("weighted", [True, False])
def test_block_pll_equals_brute_force(seed: int, weighted: bool) -> None:
    mln, world = _setup(seed)
    pll = PseudoLikelihood.from_worlds(mln, [world], weighting="predicate" if weighted else "none")
    assert pll.group_starts is not None
    value, _ = pll.value_and_gradient(np.array(mln.weights))
    assert value == pytest.approx(_brute_force(mln, world, weighted), abs=1e-9)


def test_block_pll_derivatives_equal_finite_differences() -> None:
    mln, world = _setup(3)
    n = len(mln)
    x = np.array(mln.weights)
    objective = PseudoLikelihood.from_worlds(mln, [world, world])
    penalized = Penalized(objective, x.copy(), np.arange(n), np.full(n, 0.2), np.full(n, 1.3))
    _check_derivatives(penalized, x)


def test_without_the_block_pll_flips_single_atoms() -> None:
    mln, world = _setup(0, MODEL.replace("shape!", "shape"))
    assert PseudoLikelihood.from_worlds(mln, [world]).group_starts is None


def test_generative_learning_keeps_block_semantics() -> None:
    """With one block the learned Shape unit weights reproduce its empirical frequencies
    under the block conditional (each object one of three shapes)."""
    mln = parse_mln("shape = {Round, Square, Flat}\nShape(object, shape!)\nShape(o, +s)\n")
    text = "Shape(A, Round)\nShape(B, Round)\nShape(C, Square)\nShape(D, Flat)\n"
    learned = learn_weights(mln, [parse_database(text)], method="generative", prior_stdev=1e6)
    w = np.array(learned.mln.weights)
    p = np.exp(w - np.logaddexp.reduce(w))
    assert p == pytest.approx([0.5, 0.25, 0.25], abs=1e-4)


def test_errors() -> None:
    two = MODEL + "Shape(o, Round) ^ Shape(o, Flat) => Aff(o, Throw)\n"
    mln, world = _setup(0, two)
    with pytest.raises(MlnclaError, match="it has two atoms of Shape, whose '!' makes a block"):
        PseudoLikelihood.from_worlds(mln, [world])
    mln = parse_mln(MODEL)
    world = training_worlds(mln, [parse_database(WORLD + "Color(Mug, Red)\n")])[0]
    with pytest.raises(HardConstraintError, match=r"0 true atoms in the block of Shape\(Mug,"):
        PseudoLikelihood.from_worlds(mln.with_signature(world.signature), [world])


@pytest.mark.parametrize("seed", [0, 1])
def test_conditional_likelihood_of_a_block_query_equals_brute_force(seed: int) -> None:
    """Discriminative learning with the block as the query: the CLL sums over the block's
    k values, never over worlds that break it."""
    mln, world = _setup(seed)
    cll = ConditionalLikelihood.from_worlds(mln, [world], ["Shape"])
    value, _ = cll.value_and_gradient(np.array(mln.weights))
    truth = {a: bool(world.values[a] == 1) for a in range(world.index.size)}
    worlds = enumerate_worlds(mln, hide(world, ["Shape"]))
    assert len(worlds) == 3**3
    log_z = np.logaddexp.reduce([score for _, score in worlds])
    assert value == pytest.approx(_score(mln, world, truth) - log_z, abs=1e-9)
