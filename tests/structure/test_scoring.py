"""The scoring shortcut: a candidate's Delta column appended to the weight learner's count
matrix gives the WPLL of a freshly built PseudoLikelihood of MLN + clause; the three gain
estimates are ordered (own weight <= neighbours' re-learned <= every weight)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar
from scipy.sparse import csr_matrix, hstack

from mlncla.learning.data import training_worlds
from mlncla.learning.pll import PseudoLikelihood
from mlncla.model.mln import MLN
from mlncla.structure.clauses import Clause
from mlncla.structure.columns import ColumnCache
from mlncla.structure.scoring import PllState
from mlncla.syntax import parse_database, parse_mln

MODEL = """t = {A, B, C, D}
P(t)
Q(t)
R(t, t)
P(x) ^ R(x, y) => P(y).
P(a1)
Q(a1)
R(a1, a2)
"""
WORLDS = ["P(A)\nP(B)\nQ(A)\nR(A,B)\nR(C,C)\n", "Q(B)\nQ(C)\nR(B,A)\nR(D,C)\nR(A,A)\n"]
CANDIDATES = ["!P(x) v Q(x)", "!R(x, y) v Q(y) v !Q(x)", "R(x, y) v R(y, x)", "!Q(A) v P(x)"]


def _setup(weighting: str) -> tuple[MLN, list, PllState, ColumnCache]:  # type: ignore[type-arg]
    mln = parse_mln(MODEL)
    worlds = training_worlds(mln, [parse_database(t) for t in WORLDS], separate=True)
    expanded = mln.with_signature(worlds[0].signature)
    weights = np.array([0.0, 0.4, -0.7, -1.2])  # the hard formula carries none
    state, layout = PllState.from_worlds(
        expanded.with_weights(weights),
        worlds,
        ["P", "Q", "R"],
        free=~expanded.hard,
        weighting=weighting,
    )
    return expanded, worlds, state, ColumnCache(worlds, layout)


def _candidate(text: str) -> Clause:
    clause = Clause.from_formula(parse_mln(MODEL + text + "\n").templates[-1].formula)
    assert clause is not None
    return clause.canonical()


@pytest.mark.parametrize("weighting", ["predicate", "none"])
@pytest.mark.parametrize("text", CANDIDATES)
def test_appended_column_gives_the_wpll_of_mln_plus_clause(weighting: str, text: str) -> None:
    _, worlds, state, cache = _setup(weighting)
    (column,) = cache.family(_candidate(text))
    rows, values = cache.column(int(column))
    appended = hstack(
        [state.delta, csr_matrix((values, (rows, np.zeros_like(rows))), shape=(len(state.z), 1))]
    )
    fresh = PseudoLikelihood.from_worlds(
        parse_mln(MODEL + text + "\n").with_signature(worlds[0].signature),
        worlds,
        weighting=weighting,
    )
    assert abs(appended - fresh.delta).max() == 0
    np.testing.assert_array_equal(state.atom_weight, fresh.atom_weight)
    w = np.array([0.0, 0.4, -0.7, -1.2, 0.9])
    value, _ = fresh.value_and_gradient(w)
    ours = -float(np.dot(state.atom_weight, np.logaddexp(0.0, appended @ w)))
    assert ours == pytest.approx(value, rel=1e-12)


@pytest.mark.parametrize("text", CANDIDATES)
def test_gain_estimates_are_ordered_and_adding_applies_the_estimate(text: str) -> None:
    _, _, state, cache = _setup("predicate")
    state = state.fit()
    (column,) = cache.family(_candidate(text))
    rows, values = cache.column(int(column))
    screened, weight = state.screen(cache.matrix(np.array([column])))
    change = state.relearn_with(rows, values)
    added = state.add(rows, values, change)
    refit = added.fit()
    assert screened[0] <= change.gain + 1e-9
    assert change.gain <= refit.value - state.value + 1e-9
    assert added.value - state.value == pytest.approx(change.gain, abs=1e-10)

    # The screen's one-dimensional optimum, by brute force.
    def negative(v: float) -> float:
        z = state.z.copy()
        z[rows] += values * v
        return float(np.dot(state.atom_weight, np.logaddexp(0.0, z))) + v * v / (2 * 100.0**2)

    best = minimize_scalar(negative, bounds=(-30, 30), method="bounded", options={"xatol": 1e-9})
    base = negative(0.0)
    assert screened[0] == pytest.approx(base - best.fun, abs=1e-6)
    assert weight[0] == pytest.approx(best.x, abs=1e-2)


def test_removing_undoes_adding() -> None:
    _, _, state, cache = _setup("predicate")
    state = state.fit()
    (column,) = cache.family(_candidate("!P(x) v Q(x)"))
    rows, values = cache.column(int(column))
    added = state.add(rows, values, state.relearn_with(rows, values)).fit()
    change = added.relearn_without(added.n_formulas - 1)
    removed = added.remove(added.n_formulas - 1, change)
    assert removed.n_formulas == state.n_formulas
    assert removed.value - added.value == pytest.approx(change.gain, abs=1e-10)
    assert removed.value == pytest.approx(state.value, abs=1e-6)
