"""to_cnf, negation_normal_form and expand_quantifiers keep the truth value in every world.

The evaluators here are written from first-order semantics, independently of mlncla.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from itertools import product

import pytest
from hypothesis import example, given, reject, settings
from hypothesis import strategies as st

from mlncla.errors import FormulaSizeError
from mlncla.logic.formula import (
    And,
    Atom,
    Constant,
    Equals,
    Exists,
    Forall,
    Formula,
    Iff,
    Implies,
    Not,
    Or,
    Term,
    Variable,
)
from mlncla.logic.transform import (
    Cnf,
    expand_quantifiers,
    negation_normal_form,
    substitute,
    to_cnf,
)

World = Mapping[tuple[str, tuple[str, ...]], bool]
Env = Mapping[str, str]


def _value(term: Term, env: Env) -> str:
    return env[term.name] if isinstance(term, Variable) else term.name


def holds(formula: Formula, world: World, env: Env, domain: Sequence[str]) -> bool:
    """Truth of ``formula`` in ``world`` with free variables assigned by ``env``."""
    match formula:
        case Atom(pred, args):
            return world[(pred, tuple(_value(t, env) for t in args))]
        case Equals(left, right):
            return _value(left, env) == _value(right, env)
        case Not(operand):
            return not holds(operand, world, env, domain)
        case And(ops):
            return all(holds(op, world, env, domain) for op in ops)
        case Or(ops):
            return any(holds(op, world, env, domain) for op in ops)
        case Implies(left, right):
            return not holds(left, world, env, domain) or holds(right, world, env, domain)
        case Iff(left, right):
            return holds(left, world, env, domain) == holds(right, world, env, domain)
        case Exists(names, body) | Forall(names, body):
            values = (
                holds(body, world, {**env, **dict(zip(names, combo, strict=True))}, domain)
                for combo in product(domain, repeat=len(names))
            )
            return any(values) if isinstance(formula, Exists) else all(values)
    raise AssertionError(formula)


def cnf_holds(cnf: Cnf, world: World, env: Env) -> bool:
    return all(
        any(holds(lit.atom, world, env, ()) == lit.positive for lit in clause) for clause in cnf
    )


def worlds(
    atoms: Sequence[tuple[str, tuple[str, ...]]],
) -> list[dict[tuple[str, tuple[str, ...]], bool]]:
    return [
        dict(zip(atoms, bits, strict=True)) for bits in product((False, True), repeat=len(atoms))
    ]


def free_names(formula: Formula, bound: frozenset[str] = frozenset()) -> set[str]:
    match formula:
        case Atom(_, args):
            return {t.name for t in args if isinstance(t, Variable)} - bound
        case Equals(left, right):
            return {t.name for t in (left, right) if isinstance(t, Variable)} - bound
        case Not(operand):
            return free_names(operand, bound)
        case And(ops) | Or(ops):
            return set().union(*(free_names(op, bound) for op in ops))
        case Implies(left, right) | Iff(left, right):
            return free_names(left, bound) | free_names(right, bound)
        case Exists(names, body) | Forall(names, body):
            return free_names(body, bound | frozenset(names))
    raise AssertionError(formula)


def is_nnf(formula: Formula) -> bool:
    match formula:
        case Atom() | Equals() | Not(Atom() | Equals()):
            return True
        case And(ops) | Or(ops):
            return all(is_nnf(op) for op in ops)
        case Exists(_, body) | Forall(_, body):
            return is_nnf(body)
    return False


def connectives(
    leaves: st.SearchStrategy[Formula], min_operands: int
) -> st.SearchStrategy[Formula]:
    def extend(children: st.SearchStrategy[Formula]) -> st.SearchStrategy[Formula]:
        operands = st.lists(children, min_size=min_operands, max_size=3).map(tuple)
        return st.one_of(
            children.map(Not),
            operands.map(And),
            operands.map(Or),
            st.builds(Implies, children, children),
            st.builds(Iff, children, children),
        )

    return st.recursive(leaves, extend, max_leaves=10)


# -- propositional: at most 6 distinct ground atoms, plus ground equalities ----------------
A, B = Constant("A"), Constant("B")
GROUND = (
    Atom("P", (A,)),
    Atom("P", (B,)),
    Atom("R", (A, B)),
    Atom("R", (B, A)),
    Atom("S", ()),
    Atom("R", (A, A)),
)
GROUND_KEYS = [(a.predicate, tuple(t.name for t in a.args)) for a in GROUND]
ground_formulas = connectives(st.sampled_from([*GROUND, Equals(A, A), Equals(A, B)]), 0)
p, q = GROUND[0], GROUND[1]


@settings(max_examples=300, deadline=None)
@given(ground_formulas)
@example(Or(()))
@example(And(()))
@example(Not(Or((p,))))
@example(Iff(Iff(p, q), Iff(q, Not(p))))
@example(Or((p, Not(p), Equals(A, B))))
def test_cnf_and_nnf_keep_the_truth_table(formula: Formula) -> None:
    cnf = to_cnf(formula)
    nnf = negation_normal_form(formula)
    assert is_nnf(nnf)
    for world in worlds(GROUND_KEYS):
        expected = holds(formula, world, {}, ())
        assert holds(nnf, world, {}, ()) == expected
        assert cnf_holds(cnf, world, {}) == expected


@settings(max_examples=200, deadline=None)
@given(ground_formulas)
def test_cnf_clauses_are_simplified(formula: Formula) -> None:
    for clause in to_cnf(formula):
        signed = [(lit.atom, lit.positive) for lit in clause]
        assert len(set(signed)) == len(signed), "duplicate literal"
        assert not any((atom, not sign) in signed for atom, sign in signed), "tautology kept"
        assert not any(isinstance(atom, Equals) for atom, _ in signed), "ground '=' kept"


# -- first order: quantifiers (shadowing allowed), free variables, tiny domain -------------
DOMAIN = ("A", "B")
NAMES = ("x", "y", "z")
terms = st.sampled_from([*(Variable(n) for n in NAMES), Variable("x", plus=True), A, B])
fo_leaves = st.one_of(
    st.builds(lambda t: Atom("P", (t,)), terms),
    st.builds(lambda s, t: Atom("R", (s, t)), terms, terms),
    st.just(Atom("S", ())),
    st.builds(Equals, terms, terms),
)
quantifiers = st.sampled_from([Exists, Forall])
names = st.lists(st.sampled_from(NAMES), min_size=1, max_size=2, unique=True).map(tuple)


def _with_quantifiers(children: st.SearchStrategy[Formula]) -> st.SearchStrategy[Formula]:
    return st.builds(lambda kind, ns, body: kind(ns, body), quantifiers, names, children)


fo_formulas = st.recursive(
    fo_leaves,
    lambda ch: st.one_of(_with_quantifiers(ch), connectives(ch, 1)),
    max_leaves=6,
)
FO_KEYS = [
    ("S", ()),
    *(("P", (c,)) for c in DOMAIN),
    *(("R", (c, d)) for c in DOMAIN for d in DOMAIN),
]
_x, _y = Variable("x"), Variable("y")


@settings(max_examples=120, deadline=None)
@given(fo_formulas)
@example(Exists(("x",), And((Atom("P", (_x,)), Forall(("x",), Atom("R", (_x, _x)))))))
@example(Forall(("y",), Or((Equals(_x, _y), Not(Atom("P", (_y,)))))))
@example(Not(Exists(("x", "y"), Iff(Atom("R", (_x, _y)), Equals(Variable("x", plus=True), A)))))
def test_expanded_cnf_agrees_with_first_order_semantics(formula: Formula) -> None:
    expanded = expand_quantifiers(formula, {n: DOMAIN for n in NAMES})
    try:
        # nested quantifiers under <=> can ask for 2^hundreds of clauses: such a formula is
        # refused (tests/logic/test_formula_size.py), its semantics cannot be checked here
        cnf = to_cnf(expanded, max_clauses=20_000)
    except FormulaSizeError:
        reject()
    nnf = negation_normal_form(formula)
    assert is_nnf(nnf)
    free = sorted(free_names(formula))
    for combo in product(DOMAIN, repeat=len(free)):
        env = dict(zip(free, combo, strict=True))
        for world in worlds(FO_KEYS):
            expected = holds(formula, world, env, DOMAIN)
            assert holds(nnf, world, env, DOMAIN) == expected
            assert holds(expanded, world, env, ()) == expected
            assert cnf_holds(cnf, world, env) == expected


@settings(max_examples=100, deadline=None)
@given(connectives(fo_leaves, 0))
@example(Or((Equals(_x, _y), Atom("S", ()))))
@example(Or((Equals(_x, Variable("x", plus=True)), Atom("S", ()))))
def test_cnf_with_free_variables_agrees_under_every_assignment(formula: Formula) -> None:
    # Non-ground literals stay in the CNF; they must mean the same for every assignment.
    cnf = to_cnf(formula)
    free = sorted(free_names(formula))
    for combo in product(DOMAIN, repeat=len(free)):
        env = dict(zip(free, combo, strict=True))
        for world in worlds(FO_KEYS):
            assert cnf_holds(cnf, world, env) == holds(formula, world, env, DOMAIN)


@settings(max_examples=100, deadline=None)
@given(fo_formulas, st.sampled_from(NAMES), st.sampled_from(DOMAIN))
@example(Exists(("x",), Atom("P", (_x,))), "x", "B")
def test_substitute_replaces_free_occurrences_only(formula: Formula, name: str, value: str) -> None:
    result = substitute(formula, {name: Constant(value)})
    assert name not in free_names(result)
    free = sorted(free_names(formula) - {name})
    for combo in product(DOMAIN, repeat=len(free)):
        env = dict(zip(free, combo, strict=True))
        for world in worlds(FO_KEYS):
            expected = holds(formula, world, {**env, name: value}, DOMAIN)
            assert holds(result, world, env, DOMAIN) == expected


def test_empty_domain_makes_exist_false_and_forall_true() -> None:
    body = Atom("P", (_x,))
    assert to_cnf(expand_quantifiers(Exists(("x",), body), {"x": ()})) == ((),)
    assert to_cnf(expand_quantifiers(Forall(("x",), body), {"x": ()})) == ()
    assert to_cnf(expand_quantifiers(Not(Forall(("x",), body)), {"x": ()})) == ((),)


def test_to_cnf_refuses_quantifiers() -> None:
    with pytest.raises(ValueError, match="quantifier"):
        to_cnf(Not(Exists(("x",), Atom("P", (_x,)))))
