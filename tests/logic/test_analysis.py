"""The formula walks against their naive twins (the generic walk over every term)."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from mlncla.logic.analysis import children, plus_variables, terms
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
    Variable,
)

_terms = st.one_of(
    st.builds(Variable, st.sampled_from("xyz"), st.booleans()),
    st.builds(Constant, st.sampled_from("AB")),
)
_leaves = st.one_of(
    st.builds(Atom, st.sampled_from("PQ"), st.lists(_terms, max_size=3).map(tuple)),
    st.builds(Equals, _terms, _terms),
)


def _extend(inner: st.SearchStrategy[Formula]) -> st.SearchStrategy[Formula]:
    pairs = st.lists(inner, min_size=2, max_size=3).map(tuple)
    return st.one_of(
        st.builds(Not, inner),
        st.builds(And, pairs),
        st.builds(Or, pairs),
        st.builds(Implies, inner, inner),
        st.builds(Iff, inner, inner),
        st.builds(Exists, st.just(("y",)), inner),
        st.builds(Forall, st.just(("z",)), inner),
    )


_formulas = st.recursive(_leaves, _extend, max_leaves=8)


def _naive_plus_variables(formula: Formula) -> tuple[str, ...]:
    return tuple(
        dict.fromkeys(t.name for t in terms(formula) if isinstance(t, Variable) and t.plus)
    )


def _naive_children(formula: Formula) -> tuple[Formula, ...]:
    match formula:
        case Atom() | Equals():
            return ()
        case Not(operand):
            return (operand,)
        case And(operands) | Or(operands):
            return operands
        case Implies(left, right) | Iff(left, right):
            return (left, right)
        case Exists(_, body) | Forall(_, body):
            return (body,)
    raise TypeError(formula)


@given(_formulas)
def test_plus_variables_and_children_are_their_naive_twins(formula: Formula) -> None:
    assert plus_variables(formula) == _naive_plus_variables(formula)
    assert children(formula) == _naive_children(formula)
