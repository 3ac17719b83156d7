"""Refinement operators: add / remove a literal, flip a sign; typed, capped, canonical."""

from __future__ import annotations

from mlncla.structure.candidates import Language, refinements, unit_clauses
from mlncla.structure.clauses import Clause, Slot, Var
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
    return clause.canonical()


def _language(**options: object) -> Language:
    settings: dict[str, object] = {
        "signature": SIGNATURE,
        "predicates": ("P", "Q", "R", "S"),
        "max_variables": 2,
        "max_literals": 3,
    }
    settings.update(options)
    return Language(**settings)  # type: ignore[arg-type]


def _texts(found: list[Clause]) -> set[str]:
    return {format_formula(c.to_formula(SIGNATURE)[0]) for c in found}


def _well_typed(clause: Clause) -> bool:
    seen: dict[object, str] = {}
    for lit in clause.literals:
        for term, domain in zip(lit.args, SIGNATURE.predicate(lit.predicate).domains, strict=True):
            if isinstance(term, Var | Slot) and seen.setdefault(term, domain) != domain:
                return False
    return True


def test_adding_a_literal_shares_a_variable_and_respects_domains() -> None:
    language = _language()
    found = refinements(_clause("P(x)"), language)
    expected = ["!P(x) v Q(x)", "P(x) v Q(x)", "!P(x) v R(x, y)", "P(x) v !R(y, x)"]
    assert all(_clause(text) in found for text in expected)
    assert _clause("P(x) v S(x, y)") in found  # a new variable of domain u
    assert _clause("P(x) v Q(y)") not in found  # not connected
    for clause in found:
        assert clause == clause.canonical()
        assert clause.is_proper() and clause.is_connected() and _well_typed(clause)
        assert len(clause) <= 3 and len(clause.variables()) <= 2
    assert len(found) == len(set(found))


def test_caps_on_variables_and_literals() -> None:
    found = refinements(_clause("!R(x, y) v P(y)"), _language(max_variables=2, max_literals=3))
    assert all(len(c.variables()) <= 2 for c in found)
    assert _clause("!R(x, y) v P(y) v R(y, z)") not in found
    assert not any(
        len(c) > 2 for c in refinements(_clause("!R(x, y) v P(y)"), _language(max_literals=2))
    )


def test_removing_a_literal_keeps_the_clause_connected() -> None:
    found = refinements(_clause("!P(x) v !R(x, y) v Q(y)"), _language())
    assert _clause("!R(x, y) v Q(y)") in found and _clause("!P(x) v !R(x, y)") in found
    assert _clause("!P(x) v Q(y)") not in found


def test_flipping_a_sign() -> None:
    found = refinements(_clause("!P(x) v Q(x)"), _language())
    assert _clause("P(x) v Q(x)") in found and _clause("!P(x) v !Q(x)") in found
    assert _clause("!P(x) v Q(x)") not in found  # never the clause itself


def test_constants_only_from_allowed_domains() -> None:
    language = _language(constant_domains=frozenset({"u"}))
    found = refinements(_clause("P(x)"), language)
    assert _clause("P(x) v S(x, +d)") in found  # a family: one clause per constant of u
    assert not any(
        isinstance(term, Slot) and domain == "t"
        for clause in found
        for lit in clause.literals
        for term, domain in zip(lit.args, SIGNATURE.predicate(lit.predicate).domains, strict=True)
    )
    units = set(unit_clauses(language))
    assert units == {_clause(t) for t in ("P(x)", "Q(x)", "R(x, y)", "S(x, y)", "S(x, +d)")}


def test_unit_clauses_keep_a_variable() -> None:
    units = set(unit_clauses(_language(constant_domains=frozenset({"t", "u"}))))
    assert {_clause("R(x, +c)"), _clause("R(+c, x)"), _clause("S(+c, y)")} <= units
    assert all(clause.variables() for clause in units)  # never P(+c), R(+c, +d)
