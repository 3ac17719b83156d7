"""Candidate Delta columns (closed form, all groundings at once) against the weight
learner's general construction, ``learning.pll.flip_deltas``."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mlncla.learning.data import training_worlds
from mlncla.learning.pll import flip_deltas
from mlncla.model import Evidence
from mlncla.model.mln import MLN, FormulaTemplate
from mlncla.structure.clauses import (
    Clause,
    ClauseLiteral,
    ClauseTerm,
    Const,
    Slot,
    Var,
    expansions,
)
from mlncla.structure.columns import ColumnCache, row_layout
from mlncla.syntax import parse_database, parse_mln
from tests.random_models import ATOMS, HEADER

MLN0 = parse_mln(HEADER)
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def worlds(draw: st.DrawFn) -> Evidence:
    chosen = draw(st.lists(st.booleans(), min_size=len(ATOMS), max_size=len(ATOMS)))
    text = "".join(f"{a}\n" for a, keep in zip(ATOMS, chosen, strict=True) if keep)
    return training_worlds(MLN0, [parse_database(text)])[0]


@st.composite
def families(draw: st.DrawFn) -> Clause:
    """Typed clauses over P(t), Q(t), R(t, t), S(t, u), with slots and constants."""
    t_term = st.one_of(st.integers(0, 2).map(Var), st.sampled_from([Const("A"), Slot(0)]))
    u_term = st.one_of(st.integers(3, 4).map(Var), st.sampled_from([Const("D"), Slot(1)]))
    literals = []
    for _ in range(draw(st.integers(1, 4))):
        name = draw(st.sampled_from("PQRS"))
        args: tuple[ClauseTerm, ...]
        if name in "PQ":
            args = (draw(t_term),)
        elif name == "R":
            args = (draw(t_term), draw(t_term))
        else:
            args = (draw(t_term), draw(u_term))
        literals.append(ClauseLiteral(draw(st.booleans()), name, args))
    return Clause(tuple(literals)).canonical()


def _reference(clause: Clause, world: Evidence, row_of_atom: np.ndarray, size: int) -> np.ndarray:
    formula, domains = clause.to_formula(world.signature)
    mln = MLN.from_templates(world.signature, [FormulaTemplate(formula, None, False, domains)])
    atoms, _, deltas, _ = flip_deltas(mln, world)
    column = np.zeros(size)
    np.add.at(column, row_of_atom[atoms], deltas)
    return column


@SETTINGS
@given(families(), worlds(), st.sampled_from(["predicate", "none"]))
def test_columns_equal_flip_deltas(family: Clause, world: Evidence, weighting: str) -> None:
    predicates = [p.name for p in world.signature.predicates]
    pinned = np.zeros(world.index.size, dtype=bool)
    layout = row_layout([world], predicates, [pinned], weighting)
    cache = ColumnCache([world], layout)
    ids = cache.family(family)
    assert len(ids) == sum(1 for _, c in expansions(family, world.signature) if c.is_proper())
    for column in ids:
        clause = cache.clause(int(column))
        assert clause == clause.canonical()
        rows, values = cache.column(int(column))
        dense = np.zeros(layout.size)
        dense[rows] = values
        expected = _reference(clause, world, layout.row_of_atom[0], layout.size)
        np.testing.assert_array_equal(dense, expected)


def test_rows_skip_unmodelled_and_pinned_atoms() -> None:
    world = training_worlds(MLN0, [parse_database("P(A)\nR(A,B)\n")])[0]
    pinned = np.zeros(world.index.size, dtype=bool)
    pinned[world.index.atom_id("P", ("B",))] = True
    layout = row_layout([world], ["P", "R"], [pinned], "predicate")
    assert layout.size == 3 - 1 + 9
    assert layout.row_of_atom[0][world.index.atom_id("P", ("B",))] == -1
    assert layout.row_of_atom[0][world.index.atom_id("Q", ("A",))] == -1
    np.testing.assert_allclose(layout.atom_weight, [1 / 3] * 2 + [1 / 9] * 9)
