"""A formula whose expansion or conjunctive normal form would be huge is refused at once,
with the formula and its place named: it must not take a process's memory and minutes."""

from __future__ import annotations

from pathlib import Path

import pytest

from mlncla.cli import main
from mlncla.errors import FormulaSizeError, GroundingLimitError
from mlncla.logic.formula import And, Atom, Constant, Exists, Or, Variable
from mlncla.logic.transform import expand_quantifiers, to_cnf

_y = Variable("y")


def _pairs(n: int) -> Or:
    """(P(C0) ^ Q(C0)) v ... v (P(Cn-1) ^ Q(Cn-1)): 2^n clauses in conjunctive normal form."""
    return Or(
        tuple(
            And((Atom("P", (Constant(f"C{i}"),)), Atom("Q", (Constant(f"C{i}"),))))
            for i in range(n)
        )
    )


def test_a_disjunction_of_conjunctions_within_the_limit_is_converted() -> None:
    assert len(to_cnf(_pairs(10), max_clauses=1024)) == 1024


def test_a_disjunction_of_conjunctions_beyond_the_limit_is_refused_before_it_is_built() -> None:
    with pytest.raises(FormulaSizeError) as caught:
        to_cnf(_pairs(60))  # 2^60 clauses: only refusing before building returns at all
    assert isinstance(caught.value, GroundingLimitError)
    assert caught.value.message.startswith(
        "its conjunctive normal form would have more than 100,000 clauses"
    )
    assert "H(y) <=> P(y) ^ Q(y)" in (caught.value.hint or "")


def test_an_expansion_beyond_the_limit_is_refused_before_it_is_built() -> None:
    formula = Exists(("x", "y", "z"), Atom("R", (Variable("x"), _y, Variable("z"))))
    constants = [f"C{i}" for i in range(1000)]
    with pytest.raises(FormulaSizeError) as caught:
        expand_quantifiers(formula, {"x": constants, "y": constants, "z": constants})
    assert caught.value.message == (
        "expanding its quantifiers (x, y, z over 1000 x 1000 x 1000 constants) would give "
        "1,000,000,000 atoms, more than the limit of 1,000,000"
    )
    small = expand_quantifiers(formula, {"x": ["A"], "y": ["A", "B"], "z": ["A"]})
    assert isinstance(small, Or) and len(small.operands) == 2


def test_the_cli_names_the_formula_and_its_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = tmp_path / "exists.mln"
    constants = ", ".join(f"C{i}" for i in range(24))
    model.write_text(f"t = {{{constants}}}\nP(t)\nQ(t)\nS(t)\n1 S(x) => EXIST y (P(y) ^ Q(y))\n")
    assert main(["infer", str(model), "-q", "S"]) == 1
    err = capsys.readouterr().err
    assert err.startswith(
        f"error: {model}:5:1: formula 'S(x) => (EXIST y P(y) ^ Q(y))': its conjunctive normal "
        "form would have more than 100,000 clauses"
    ), err
    assert "hint: split the formula" in err
    assert "Traceback" not in err
