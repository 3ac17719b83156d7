"""CLL and PLL against brute-force twins; gradients and Hessians against finite differences."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mlncla.grounding.reference import enumerate_worlds, evaluate
from mlncla.learning.cll import ConditionalLikelihood
from mlncla.learning.data import hide, training_worlds
from mlncla.learning.objective import Penalized
from mlncla.learning.pll import PseudoLikelihood
from mlncla.logic.analysis import free_variables
from mlncla.model import Evidence
from mlncla.model.mln import MLN
from mlncla.syntax import parse_database, parse_mln
from tests.random_models import ATOMS, model_text

SETTINGS = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def world_text(draw: st.DrawFn) -> str:
    chosen = draw(st.lists(st.booleans(), min_size=len(ATOMS), max_size=len(ATOMS)))
    return "".join(f"{a}\n" for a, keep in zip(ATOMS, chosen, strict=True) if keep)


def _score(mln: MLN, world: Evidence, truth: dict[int, bool]) -> float:
    total = 0.0
    for i, f in enumerate(mln.formulas):
        domains = {
            v: world.signature.domain(d).constants
            for v, d in mln.templates[f.template].variable_domains
        }
        names = free_variables(f.formula)
        for combo in itertools.product(*(domains[n] for n in names)):
            if evaluate(f.formula, truth, world, domains, dict(zip(names, combo, strict=True))):
                total += float(mln.weights[i])
    return total


def _setup(model: str, db: str, weights_seed: int) -> tuple[MLN, Evidence]:
    mln = parse_mln(model)
    world = training_worlds(mln, [parse_database(db)])[0]
    mln = mln.with_signature(world.signature)
    rng = np.random.default_rng(weights_seed)
    return mln.with_weights(rng.normal(0, 1.5, len(mln))), world


@SETTINGS
@given(model=model_text(), db=world_text(), seed=st.integers(0, 1000))
def test_exact_cll_equals_brute_force(model: str, db: str, seed: int) -> None:
    mln, world = _setup(model, db, seed)
    query = ["P", "Q"]
    cll = ConditionalLikelihood.from_worlds(mln, [world], query)
    value, _ = cll.value_and_gradient(np.array(mln.weights))
    truth = {a: bool(world.values[a] == 1) for a in range(world.index.size)}
    worlds = enumerate_worlds(mln, hide(world, query))
    log_z = np.logaddexp.reduce([score for _, score in worlds])
    assert value == pytest.approx(_score(mln, world, truth) - log_z, abs=1e-9)


@SETTINGS
@given(model=model_text(), db=world_text(), seed=st.integers(0, 1000), weighted=st.booleans())
def test_pll_equals_brute_force(model: str, db: str, seed: int, weighted: bool) -> None:
    mln, world = _setup(model, db, seed)
    pll = PseudoLikelihood.from_worlds(mln, [world], weighting="predicate" if weighted else "none")
    value, _ = pll.value_and_gradient(np.array(mln.weights))
    truth = {a: bool(world.values[a] == 1) for a in range(world.index.size)}
    base = _score(mln, world, truth)
    expected = 0.0
    for a in range(world.index.size):
        flipped = dict(truth)
        flipped[a] = not truth[a]
        other = _score(mln, world, flipped)
        name, _ = world.index.atom(a)
        weight = 1.0 / world.index.count(name) if weighted else 1.0
        expected += weight * (base - np.logaddexp(base, other))
    assert value == pytest.approx(expected, abs=1e-9)


def _check_derivatives(problem: Penalized, x: np.ndarray) -> None:  # type: ignore[type-arg]
    value, gradient = problem.value_and_gradient(x)
    h = 1e-6
    for i in range(len(x)):
        e = np.zeros_like(x)
        e[i] = h
        numeric = (problem.value_and_gradient(x + e)[0] - problem.value_and_gradient(x - e)[0]) / (
            2 * h
        )
        assert gradient[i] == pytest.approx(numeric, rel=1e-5, abs=1e-6)
    v = np.random.default_rng(0).normal(size=len(x))
    numeric_hv = (
        problem.value_and_gradient(x + h * v)[1] - problem.value_and_gradient(x - h * v)[1]
    ) / (2 * h)
    np.testing.assert_allclose(problem.hessian_vector(x, v), numeric_hv, rtol=1e-4, atol=1e-5)
    diagonal = problem.hessian_diagonal(x)
    for i in range(len(x)):
        e = np.zeros_like(x)
        e[i] = 1.0
        assert diagonal[i] == pytest.approx(problem.hessian_vector(x, e)[i], rel=1e-9, abs=1e-9)
    # The dense Hessian, column by column, against central differences of the gradient.
    matrix = problem.hessian_matrix(x)
    for i in range(len(x)):
        e = np.zeros_like(x)
        e[i] = h
        column = (problem.value_and_gradient(x + e)[1] - problem.value_and_gradient(x - e)[1]) / (
            2 * h
        )
        np.testing.assert_allclose(matrix[:, i], column, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(np.diag(matrix), diagonal, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(matrix, matrix.T, rtol=1e-9, atol=1e-12)
    assert math.isfinite(value)


@SETTINGS
@given(model=model_text(), db=world_text(), seed=st.integers(0, 1000))
def test_gradients_equal_finite_differences(model: str, db: str, seed: int) -> None:
    mln, world = _setup(model, db, seed)
    n = len(mln)
    mean = np.full(n, 0.3)
    stdev = np.full(n, 1.7)
    free = np.arange(n)
    x = np.array(mln.weights)
    for objective in (
        ConditionalLikelihood.from_worlds(mln, [world], ["P", "Q"]),
        PseudoLikelihood.from_worlds(mln, [world]),
    ):
        _check_derivatives(Penalized(objective, x.copy(), free, mean, stdev), x)


def _summed(atoms, formulas, deltas):  # type: ignore[no-untyped-def]
    table: dict[tuple[int, int], float] = {}
    for a, f, d in zip(atoms.tolist(), formulas.tolist(), deltas.tolist(), strict=True):
        table[(a, f)] = table.get((a, f), 0.0) + d
    return {k: v for k, v in table.items() if v != 0.0}


PLUS_MODEL = (
    "t = {A, B, C}\nc = {X, Y}\nP(t)\nQ(t, c)\nR(t, t)\n"
    "1 P(x) => Q(x, +k)\n1 Q(x, +k) ^ R(x, y) => Q(y, +j)\nR(x, y) => R(y, x).\n"
)


@SETTINGS
@given(
    model=st.one_of(
        model_text(allow_hard=True),
        st.just(PLUS_MODEL),
        st.just(PLUS_MODEL.replace("R(x, y) => R(y, x).", "-0.5 R(x, y) => R(y, x)")),
    ),
    seed=st.integers(0, 2**16),
)
def test_piecewise_flip_deltas_equal_the_whole_network_twin(model: str, seed: int) -> None:
    from mlncla.errors import HardConstraintError
    from mlncla.learning.flips_reference import flip_pieces
    from mlncla.learning.pll import _flip_deltas_reference

    def _flip_deltas(mln: MLN, world: Evidence):  # type: ignore[no-untyped-def]
        pieces, pinned = flip_pieces(mln, world)
        if not pieces:
            return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), pinned
        return (*(np.concatenate([p[k] for p in pieces]) for k in range(3)), pinned)

    mln = parse_mln(model)
    rng = np.random.default_rng(seed)
    lines = []
    for decl in mln.signature.predicates:
        pools = [mln.signature.domain(d).constants or ("A", "B") for d in decl.domains]
        for args in itertools.product(*pools):
            if rng.random() < 0.5:
                lines.append(f"{decl.name}({', '.join(args)})")
    db = parse_database("\n".join(lines) + "\n") if lines else parse_database("")
    world = training_worlds(mln, [db])[0]
    mln = mln.with_signature(world.signature)
    try:
        expected = _flip_deltas_reference(mln, world)
    except HardConstraintError as error:
        with pytest.raises(HardConstraintError) as raised:
            _flip_deltas(mln, world)
        # the same formula, at the same place (grounding may also name the atoms), when
        # only one can be violated (else each path names the first it finds)
        hard = [t.span for t in mln.templates if t.hard]
        assert raised.value.span in hard
        if len(hard) == 1:
            assert raised.value.span == error.span
            assert raised.value.message.split("'")[1] == error.message.split("'")[1]
        return
    found = _flip_deltas(mln, world)
    assert _summed(*found[:3]) == _summed(*expected[:3])
    np.testing.assert_array_equal(found[3], expected[3])
