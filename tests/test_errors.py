"""One test per error class: the class, the position (line:col) and the wording."""

from __future__ import annotations

import pickle
from pathlib import Path

import pytest

from mlncla import errors
from mlncla.logic.formula import And, Atom, Exists, Variable
from mlncla.model import Evidence
from mlncla.model.typing import check_formula
from mlncla.syntax import load_database, load_mln, parse_database, parse_mln

HEADER = "person = {Anna, Bob}\nSmokes(person)\nFriends(person, person)\n"


def _mln_error(text: str, kind: type[Exception]) -> errors.MlnclaError:
    with pytest.raises(kind) as info:
        parse_mln(text, path="m.mln")
    error = info.value
    assert isinstance(error, errors.MlnclaError)
    return error


def _db_error(model: str, db: str, kind: type[Exception]) -> errors.MlnclaError:
    mln = parse_mln(model, path="m.mln")
    with pytest.raises(kind) as info:
        Evidence.from_databases(mln.signature, [parse_database(db, path="e.db")])
    error = info.value
    assert isinstance(error, errors.MlnclaError)
    return error


def _at(error: errors.MlnclaError, line: int, column: int) -> None:
    assert error.span is not None
    assert (error.span.line, error.span.column) == (line, column), str(error)


def test_syntax_error_points_at_token_and_lists_expected() -> None:
    error = _mln_error(HEADER + "1.0 Smokes(x) ^ ^ Friends(x, y)\n", errors.MlnSyntaxError)
    _at(error, 4, 17)
    text = str(error)
    assert text.startswith("m.mln:4:17: unexpected '^'")
    assert "    1.0 Smokes(x) ^ ^ Friends(x, y)\n                    ^" in text
    assert "hint: expected" in text


def test_unexpected_character() -> None:
    error = _mln_error(HEADER + "1.0 Smokes(x) & Smokes(y)\n", errors.MlnSyntaxError)
    _at(error, 4, 15)
    assert "unexpected character '&'" in str(error)


def test_unclosed_parenthesis_reports_end_of_file() -> None:
    error = _mln_error(HEADER + "1.0 (Smokes(x) ^ Smokes(y)\n", errors.MlnSyntaxError)
    assert "unexpected end of file" in str(error)
    assert "')'" in str(error)


def test_hard_formula_with_weight() -> None:
    error = _mln_error(HEADER + "2.0 Smokes(x).\n", errors.MlnSyntaxError)
    _at(error, 4, 1)
    assert "hard formula (ending in '.') must not have a weight" in str(error)


@pytest.mark.parametrize(
    ("line", "column", "construct"),
    [
        ("logx(0.3) Smokes(x)", 1, "probabilities instead of weights"),
        ("1.0 Smokes(x) * -(Length(s) - 0.1)^2", 15, "numeric features ('* -(Length(s)"),
        ("1.0 Smokes(x) * -(Length(s) - 0.1)^2", 15, "hybrid MLNs in Alchemy"),
        ("-2:20 Smokes(x)", 1, "decision-theoretic utilities ('-2:20'"),
        ("*Cancer(person)", 2, "'*Cancer(...)' declares a closed-world predicate"),
        ("*Cancer(person)", 2, "Tuffy/rockIt"),
        ("1.0 Friends(x, y) => Friends(x, y+1)", 34, "arithmetic terms"),
        ("1.0 Friends(x, y) => Friends(x, y++)", 34, "Alchemy's internal functions"),
    ],
)
def test_unsupported_constructs_are_named(line: str, column: int, construct: str) -> None:
    error = _mln_error(HEADER + line + "\n", errors.UnsupportedSyntaxError)
    _at(error, 4, column)
    assert construct in str(error)
    assert "not supported" in str(error)


def test_unsupported_in_database() -> None:
    with pytest.raises(errors.UnsupportedSyntaxError) as info:
        parse_database("Smokes(Anna)\n0.7 Smokes(Bob)\n", path="e.db")
    _at(info.value, 2, 1)
    assert "soft evidence" in str(info.value)
    with pytest.raises(errors.UnsupportedSyntaxError) as info:
        parse_database("Smokes(motherOf(Anna))\n", path="e.db")
    _at(info.value, 1, 8)
    assert "function terms inside evidence atoms ('motherOf(...)')" in str(info.value)


def test_function_value_written_the_wrong_way_round() -> None:
    with pytest.raises(errors.MlnSyntaxError) as info:
        parse_database("Age(Anna) = 3\n", path="e.db")
    _at(info.value, 1, 1)
    assert "a function value is written value first: '3 = Age(Anna)'" in str(info.value)


@pytest.mark.parametrize(
    ("line", "kind", "column", "wording"),
    [
        ("1.0 Smokes(mother(x))", errors.UndeclaredPredicateError, 12, "function 'mother' is"),
        ("1.0 Friends(x, Smokes(x))", errors.DeclarationError, 16, "'Smokes' is declared as a"),
    ],
)
def test_function_term_of_something_that_is_not_a_function(
    line: str, kind: type[Exception], column: int, wording: str
) -> None:
    error = _mln_error(HEADER + line + "\n", kind)
    _at(error, 4, column)
    assert wording in str(error)


def test_function_with_the_wrong_number_of_arguments() -> None:
    error = _mln_error(
        HEADER + "person mother(person)\n1.0 Smokes(mother(x, x))\n", errors.ArityError
    )
    _at(error, 5, 12)
    assert "function 'mother' takes 1 argument but is given 2" in str(error)
    assert "person mother(person)" in str(error)


def test_function_value_for_a_predicate() -> None:
    error = _db_error(HEADER, "Anna = Friends(Bob)\n", errors.DeclarationError)
    _at(error, 1, 1)
    assert "'Friends' is declared as a predicate" in str(error)


def test_variable_in_database() -> None:
    with pytest.raises(errors.MlnSyntaxError) as info:
        parse_database("Smokes(anna)\n", path="e.db")
    _at(info.value, 1, 8)
    assert "reads as a variable" in str(info.value)
    assert "'Anna'" in str(info.value)


def test_undeclared_predicate_in_formula_with_did_you_mean() -> None:
    error = _mln_error(HEADER + "1.5 Smoke(x) => Friends(x, x)\n", errors.UndeclaredPredicateError)
    _at(error, 4, 5)
    assert "predicate 'Smoke' is not declared; did you mean 'Smokes'?" in str(error)
    assert isinstance(error, KeyError)


def test_undeclared_predicate_without_close_match_gives_declaration_hint() -> None:
    error = _mln_error(HEADER + "1.5 Zebra(x) ^ Smokes(x)\n", errors.UndeclaredPredicateError)
    assert "did you mean" not in str(error)
    assert "declare it before its first use" in str(error)


def test_arity_mismatch() -> None:
    error = _mln_error(HEADER + "1.0 Friends(x)\n", errors.ArityError)
    _at(error, 4, 5)
    assert "predicate 'Friends' takes 2 arguments but is given 1" in str(error)
    assert "Friends(person, person)" in str(error)


def test_arity_mismatch_in_database() -> None:
    error = _db_error(HEADER, "Smokes(Anna)\nSmokes(Anna, Bob)\n", errors.ArityError)
    _at(error, 2, 1)
    assert "takes 1 argument but is given 2" in str(error)


def test_constant_outside_declared_domain() -> None:
    error = _mln_error(HEADER + "1 Friends(Anna, Bobb)\n", errors.DomainError)
    _at(error, 4, 17)
    text = str(error)
    assert "constant 'Bobb' (argument 2 of Friends) is not in the declared domain 'person'" in text
    assert "did you mean 'Bob'?" in text


def test_block_with_two_true_atoms() -> None:
    model = "throw = {T1}\nface = {F1, F2}\nOutcome(throw, face!)\n"
    error = _db_error(model, "Outcome(T1, F1)\nOutcome(T1, F2)\n", errors.BlockConstraintError)
    _at(error, 2, 1)
    assert "'Outcome(T1,F2)' and 'Outcome(T1,F1)' (at e.db:1:1) are both true" in str(error)
    assert "marked '!' (exactly one true)" in str(error)


def test_contradictory_evidence() -> None:
    error = _db_error(HEADER, "Smokes(Anna)\n\n!Smokes(Anna)\n", errors.ContradictoryEvidenceError)
    _at(error, 3, 1)
    assert "'!Smokes(Anna)' contradicts 'Smokes(Anna)' at e.db:1:1" in str(error)


def test_contradiction_across_databases() -> None:
    mln = parse_mln(HEADER)
    first = parse_database("Smokes(Bob)\n", path="a.db")
    second = parse_database("?Smokes(Bob)\n", path="b.db")
    with pytest.raises(errors.ContradictoryEvidenceError) as info:
        Evidence.from_databases(mln.signature, [first, second])
    assert str(info.value).startswith("b.db:1:1: '?Smokes(Bob)' contradicts 'Smokes(Bob)' at a.db")


@pytest.mark.parametrize(
    ("line", "column", "wording"),
    [
        ("1.0 Smokes(+Anna)", 12, "'+' marks a variable, but 'Anna' is a constant"),
        ("1.0 EXIST y Friends(x, +y)", 25, "'+' on quantified variable 'y'"),
    ],
)
def test_misplaced_plus(line: str, column: int, wording: str) -> None:
    error = _mln_error(HEADER + line + "\n", errors.TemplateError)
    _at(error, 4, column)
    assert wording in str(error)


def test_variable_of_unknown_domain() -> None:
    error = _mln_error(HEADER + "1.0 Smokes(x) ^ y = z\n", errors.TypeConflictError)
    _at(error, 4, 17)
    assert "cannot tell the domain of variable 'y'" in str(error)


def test_plus_outside_an_argument_is_a_syntax_error() -> None:
    error = _mln_error(HEADER + "1.0 Smokes(x) ^ +y = x\n", errors.MlnSyntaxError)
    _at(error, 4, 17)


def test_type_conflict() -> None:
    model = HEADER + "place = {Home}\nAt(person, place)\n1.0 At(x, y) ^ Friends(x, y)\n"
    error = _mln_error(model, errors.TypeConflictError)
    _at(error, 6, 27)
    assert "variable 'y' is used as 'person' (argument 2 of Friends)" in str(error)
    assert "and as 'place' (argument 2 of At)" in str(error)


def test_conflicting_redeclaration() -> None:
    error = _mln_error(HEADER + "Smokes(person, person)\n", errors.ArityError)
    assert "takes 1 argument" in str(error)
    block = _mln_error(HEADER + "Smokes(person!)\n", errors.DeclarationError)
    _at(block, 4, 1)
    assert "declared again differently (first as Smokes(person) at m.mln:2:1)" in str(block)


def test_declaration_with_weight() -> None:
    error = _mln_error("t = {A}\n2.0 Outcome(t!)\n", errors.DeclarationError)
    assert "cannot have a weight" in str(error)


def test_block_marker_inside_formula() -> None:
    model = "t = {A}\nOutcome(t!)\n"
    error = _mln_error(model + "1.0 Outcome(x!) ^ Outcome(x)\n", errors.MlnSyntaxError)
    _at(error, 3, 5)
    assert "only a predicate declaration may have" in str(error)


def test_shadowed_quantified_variable_in_a_built_formula() -> None:
    # Text renames a shadowing variable apart (Alchemy's scoping); a formula built in code
    # that reuses a name is refused instead of guessed at.
    x = Variable("x")
    formula = And((Atom("Smokes", (x,)), Exists(("x",), Atom("Smokes", (x,)))))
    with pytest.raises(errors.SemanticError) as info:
        check_formula(formula, parse_mln(HEADER).signature)
    assert "quantified variable 'x' shadows another variable" in str(info.value)


def test_bad_integer_range() -> None:
    error = _mln_error("n = {5,...,1}\n", errors.MlnSyntaxError)
    assert "is empty (first > last)" in str(error)
    error = _mln_error("n = {1,...}\n", errors.MlnSyntaxError)
    assert "{first,...,last}" in str(error)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(errors.InputFileError) as info:
        load_mln(tmp_path / "nope.mln")
    assert isinstance(info.value, OSError)
    assert "file not found" in str(info.value)
    with pytest.raises(errors.InputFileError):
        load_database(tmp_path / "nope.db")


def test_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "bad.db"
    path.write_bytes(b"Smokes(\xff)\n")
    with pytest.raises(errors.InputFileError) as info:
        load_database(path)
    assert "not UTF-8" in str(info.value)


def test_include_missing_and_cycle(tmp_path: Path) -> None:
    (tmp_path / "a.mln").write_text('t = {A}\n#include "b.mln"\n')
    (tmp_path / "b.mln").write_text('P(t)\n#include "a.mln"\n')
    with pytest.raises(errors.IncludeError) as info:
        load_mln(tmp_path / "a.mln")
    assert "#include cycle: a.mln -> b.mln -> a.mln" in str(info.value)
    _at(info.value, 2, 1)
    (tmp_path / "c.mln").write_text('#include "missing.mln"\n')
    with pytest.raises(errors.IncludeError) as info:
        load_mln(tmp_path / "c.mln")
    assert "no such file" in str(info.value)


def test_errors_pickle_with_position() -> None:
    error = _mln_error(HEADER + "1.0 Friends(x)\n", errors.ArityError)
    copy = pickle.loads(pickle.dumps(error))
    assert type(copy) is errors.ArityError
    assert str(copy) == str(error)


def test_every_error_class_is_an_mlncla_error_and_a_builtin() -> None:
    builtins = (ValueError, KeyError, OSError, MemoryError, RuntimeError)
    for name in errors.__all__:
        cls = getattr(errors, name)
        if isinstance(cls, type) and issubclass(cls, Exception) and cls is not errors.MlnclaError:
            assert issubclass(cls, errors.MlnclaError), name
            assert issubclass(cls, builtins), name


def test_function_value_of_the_wrong_type() -> None:
    model = HEADER + "place = {Home}\nplace homeOf(person)\n1.0 Friends(x, homeOf(x))\n"
    error = _mln_error(model, errors.TypeConflictError)
    _at(error, 6, 16)
    assert "the value of homeOf(...) is used as 'person' (argument 2 of Friends)" in str(error)
    assert "homeOf returns a 'place'" in str(error)
