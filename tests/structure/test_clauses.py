"""Clauses: canonical form up to renaming and order, checks, subsumption, conversion."""

from __future__ import annotations

import random

from hypothesis import given, settings
from hypothesis import strategies as st

from mlncla.structure.clauses import Clause, ClauseLiteral, Const, Slot, Var, expansions
from mlncla.syntax import format_formula, parse_mln

HEADER = """t = {A, B, C}
u = {D, E}
P(t)
Q(t)
R(t, t)
S(t, u)
"""
SIGNATURE = parse_mln(HEADER).signature


def _clause(text: str) -> Clause:
    clause = Clause.from_formula(parse_mln(HEADER + text + "\n").templates[0].formula)
    assert clause is not None
    return clause


@st.composite
def clauses(draw: st.DrawFn) -> Clause:
    n = draw(st.integers(1, 5))
    literals = []
    for _ in range(n):
        name, arity = draw(st.sampled_from([("P", 1), ("Q", 1), ("R", 2)]))
        args = tuple(Var(draw(st.integers(0, 3))) for _ in range(arity))
        literals.append(ClauseLiteral(draw(st.booleans()), name, args))
    return Clause(tuple(literals))


@settings(max_examples=200, deadline=None)
@given(clauses(), st.randoms(use_true_random=False))
def test_canonical_ignores_literal_order_and_variable_names(
    clause: Clause, rnd: random.Random
) -> None:
    numbers = list(range(4))
    rnd.shuffle(numbers)
    literals = [
        ClauseLiteral(
            lit.positive,
            lit.predicate,
            tuple(Var(numbers[t.index]) if isinstance(t, Var) else t for t in lit.args),
        )
        for lit in clause.literals
    ]
    rnd.shuffle(literals)
    renamed = Clause(tuple(literals))
    assert renamed.canonical() == clause.canonical()
    assert clause.canonical().canonical() == clause.canonical()


def test_canonical_tells_different_clauses_apart() -> None:
    assert _clause("!R(x, y) v P(y)").canonical() != _clause("!R(x, y) v P(x)").canonical()
    assert _clause("R(x, y) v P(x)").canonical() != _clause("!R(x, y) v P(x)").canonical()


def test_proper_and_connected() -> None:
    clause = Clause((ClauseLiteral(True, "P", (Var(0),)), ClauseLiteral(False, "P", (Var(0),))))
    assert not clause.is_proper()  # a tautology
    twice = Clause((ClauseLiteral(True, "P", (Var(0),)), ClauseLiteral(True, "P", (Var(0),))))
    assert not twice.is_proper()
    assert _clause("!R(x, y) v P(y)").is_connected()
    assert not _clause("P(x) v Q(y)").is_connected()


def test_subsumption_and_equivalence() -> None:
    planted = _clause("!P(x) v !R(x, y) v Q(y)")
    longer = _clause("!P(x) v !R(x, y) v !R(x, z) v Q(y)")
    weaker = _clause("!P(x) v !R(x, y) v Q(y) v Q(x)")
    assert planted.equivalent(longer)  # z = y turns one into the other
    assert planted.subsumes(weaker) and not weaker.subsumes(planted)
    assert not planted.subsumes(_clause("!P(x) v R(x, y) v Q(y)"))


def test_slots_expand_to_every_constant_row_major() -> None:
    family = _clause("!P(x) v S(x, +d)").canonical()
    assert family.slots() == (0,)
    expanded = [
        format_formula(c.to_formula(SIGNATURE)[0]) for _, c in expansions(family, SIGNATURE)
    ]
    assert expanded == ["!P(t) v S(t, D)", "!P(t) v S(t, E)"]
    assert family.family_size(SIGNATURE) == 2
    two = Clause(
        (ClauseLiteral(True, "R", (Var(0), Slot(0))), ClauseLiteral(True, "S", (Var(0), Slot(1))))
    )
    assert [v for v, _ in expansions(two, SIGNATURE)][:3] == [
        {0: "A", 1: "D"},
        {0: "A", 1: "E"},
        {0: "B", 1: "D"},
    ]


def test_formula_round_trip_names_variables_by_domain() -> None:
    clause = _clause("R(x, y) => S(x, D)").canonical()
    formula, domains = clause.to_formula(SIGNATURE)
    assert format_formula(formula) == "!R(t, t2) v S(t, D)"
    assert dict(domains) == {"t": "t", "t2": "t"}
    again = _clause(format_formula(formula))
    assert again.canonical() == clause
    assert any(Const("D") in lit.args for lit in clause.literals)


def test_formulas_that_are_not_clauses() -> None:
    assert Clause.from_formula(parse_mln(HEADER + "P(x) ^ Q(x)\n").templates[0].formula) is None
    assert Clause.from_formula(parse_mln(HEADER + "EXIST y R(x, y)\n").templates[0].formula) is None
    assert (
        Clause.from_formula(parse_mln(HEADER + "P(x) v x = y v Q(y)\n").templates[0].formula)
        is None
    )
