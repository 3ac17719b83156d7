"""World assumptions on every query path, checked against brute-force enumeration, and the
warnings that name them."""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Sequence
from pathlib import Path

import pytest

from mlncla.cli import main
from mlncla.datasets import dataset_path
from mlncla.errors import SemanticError, UndeclaredPredicateError
from mlncla.inference import explain, infer
from mlncla.inference.assumptions import check_world_options
from mlncla.knowledge import CumulativeLearner, LearnerConfig
from mlncla.model.evidence import Evidence
from mlncla.store import KnowledgeBase
from mlncla.syntax import load_database, parse_database, parse_mln

W_ROUND, W_SQUARE, W_PRIOR = 1.5, -0.7, 0.4
MODEL = f"""
shape = {{Round, Square}}
Shape(object, shape)
Color(object, color)
Aff(object, action)
{W_ROUND} Shape(o, Round) => Aff(o, Throw)
{W_SQUARE} Shape(o, Square) => Aff(o, Throw)
{W_PRIOR} Shape(o, Round)
"""
EVIDENCE = "Color(Cup, Red)\n"


def _brute_force(world: str) -> dict[str, float]:
    """P(Aff(Cup,Throw)) and the Shape marginals, enumerating every world the assumption
    allows (closed: no shape; open: any subset; functional: exactly one)."""
    totals = {"Aff(Cup,Throw)": 0.0, "Shape(Cup,Round)": 0.0, "Shape(Cup,Square)": 0.0}
    z = 0.0
    for r, s, a in itertools.product((0, 1), repeat=3):
        if world == "closed" and (r or s):
            continue
        if world == "functional" and r + s != 1:
            continue
        score = W_ROUND * ((not r) or a) + W_SQUARE * ((not s) or a) + W_PRIOR * r
        weight = math.exp(score)
        z += weight
        totals["Aff(Cup,Throw)"] += weight * a
        totals["Shape(Cup,Round)"] += weight * r
        totals["Shape(Cup,Square)"] += weight * s
    return {k: v / z for k, v in totals.items()}


def _learner(functional: bool = False) -> CumulativeLearner:
    text = MODEL.replace("Shape(object, shape)", "Shape(object, shape!)") if functional else MODEL
    return CumulativeLearner.from_mln(parse_mln(text), LearnerConfig(query=("Aff",)))


@pytest.mark.parametrize(
    ("functional", "closed", "world"),
    [(False, (), "open"), (False, ("Shape",), "closed"), (True, (), "functional")],
)
def test_learner_query_world_matches_brute_force(
    functional: bool, closed: tuple[str, ...], world: str
) -> None:
    result = _learner(functional).query(parse_database(EVIDENCE), closed_world=closed)
    expected = _brute_force(world)["Aff(Cup,Throw)"]
    assert result.probability("Aff(Cup,Throw)") == pytest.approx(expected, abs=1e-12)
    assert bool(result.exact.all())


def test_closed_world_on_an_evidence_object_changes_the_answer() -> None:
    learner = _learner()
    evidence = Evidence.from_databases(
        learner._query_mln().signature, [parse_database(EVIDENCE)], query=["Aff"]
    )
    opened = learner.query(evidence).probability("Aff(Cup,Throw)")
    closed = learner.query(evidence, closed_world=["Shape"]).probability("Aff(Cup,Throw)")
    assert opened == pytest.approx(_brute_force("open")["Aff(Cup,Throw)"], abs=1e-12)
    assert closed == pytest.approx(0.5, abs=1e-12)


def test_kb_query_closed_world_changes_the_answer(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model, evidence, kb = tmp_path / "m.mln", tmp_path / "e.db", tmp_path / "robot.kb"
    model.write_text(MODEL)
    evidence.write_text(EVIDENCE)
    assert main(["kb", "init", str(kb), "--mln", str(model), "--query", "Aff"]) == 0
    capsys.readouterr()
    answers = {}
    for world, flags in (("open", []), ("closed", ["--closed-world", "Shape"])):
        assert main(["kb", "query", str(kb), "-e", str(evidence), *flags]) == 0
        captured = capsys.readouterr()
        name, value = captured.out.split()
        assert name == "Aff(Cup,Throw)"
        answers[world] = float(value)
        assert f"Shape is {world} world" in captured.err
    for world, value in answers.items():
        assert value == pytest.approx(_brute_force(world)["Aff(Cup,Throw)"], abs=1e-6)
    assert answers["open"] != pytest.approx(answers["closed"], abs=1e-3)


def test_warning_names_the_object_the_predicate_and_the_assumption() -> None:
    for functional, taken in ((False, "open world"), (True, "a functional block")):
        result = _learner(functional).query(parse_database(EVIDENCE))
        (warning,) = result.diagnostics.warnings
        assert warning.startswith(f"1 queried object (Cup) has no Shape atom; Shape is {taken}")
    closed = _learner().query(parse_database(EVIDENCE), closed_world=["Shape"])
    assert "its atoms are taken as false for it" in closed.diagnostics.warnings[0]


def test_no_warning_when_every_object_has_the_property() -> None:
    result = _learner().query(parse_database("Shape(Cup, Round)\nShape(Box, Square)"))
    assert result.diagnostics.warnings == ()


def test_many_objects_are_summarised() -> None:
    objects = [f"O{i}" for i in range(9)]
    text = "".join(f"Color({o}, Red)\n" for o in objects)
    (warning,) = _learner().query(parse_database(text)).diagnostics.warnings
    assert warning.startswith("9 queried objects (O0, O1, O2, O3, O4, O5, ...) have no Shape atom")


def test_explanation_lists_the_values_averaged_over() -> None:
    result = _learner(functional=True).query(parse_database(EVIDENCE))
    found = explain(result, "Aff(Cup,Throw)")
    expected = _brute_force("functional")
    assert dict(found.averaged) == pytest.approx(
        {k: v for k, v in expected.items() if k.startswith("Shape")}, abs=1e-12
    )
    assert "averaged over 2 unobserved atoms (their probabilities): Shape(Cup,Round) " in (
        found.format()
    )


def test_infer_json_carries_the_warnings(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model, evidence = tmp_path / "m.mln", tmp_path / "e.db"
    model.write_text(MODEL)
    evidence.write_text(EVIDENCE)
    assert main(["infer", str(model), "-e", str(evidence), "-q", "Aff", "--format", "json"]) == 0
    captured = capsys.readouterr()
    assert "has no Shape atom; Shape is open world" in captured.out
    assert "warning: 1 queried object (Cup) has no Shape atom" in captured.err


@pytest.mark.parametrize(
    ("closed", "opened", "error", "message"),
    [
        (["Shap"], [], UndeclaredPredicateError, "'Shap' is not declared; did you mean 'Shape'"),
        ([], ["Colour"], UndeclaredPredicateError, "did you mean 'Color'"),
        (["Aff"], [], SemanticError, "query predicate 'Aff' cannot be closed world"),
        (["Shape"], ["Shape"], SemanticError, "'Shape' is given as both closed world and open"),
    ],
)
def test_bad_world_options(
    closed: list[str], opened: list[str], error: type[Exception], message: str
) -> None:
    with pytest.raises(error, match=message):
        _learner().query(parse_database(EVIDENCE), closed_world=closed, open_world=opened)
    with pytest.raises(error, match=message):
        check_world_options(parse_mln(MODEL).signature, ["Aff"], closed, opened)


@pytest.fixture(scope="module")
def affordance(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, Path]:
    """The affordance MLN learned on the 40 training objects without '!' (by ``learn``, as
    ``learnwts``, and by a knowledge base's first step), and the 22 test objects without
    their HasWeight/HasSize lines."""
    zhu2014 = dataset_path("zhu2014")
    folder = tmp_path_factory.mktemp("affordance")
    learned, partial, kb = folder / "learned.mln", folder / "test_partial.db", folder / "r.kb"
    lines = (zhu2014 / "test.db").read_text().splitlines()
    kept = [x for x in lines if not x.startswith(("HasWeight", "HasSize"))]
    partial.write_text("".join(f"{x}\n" for x in kept))
    model, train = str(zhu2014 / "affordance.mln"), str(zhu2014 / "train.db")
    assert main(["learn", model, "-t", train, "-q", "HasAffordance", "-o", str(learned)]) == 0
    assert (
        main(["kb", "init", str(kb), "--mln", model, "--query", "HasAffordance", "--db", train])
        == 0
    )
    return learned, partial, kb


def _open_world_warnings(warnings: Sequence[str]) -> None:
    for predicate in ("HasWeight", "HasSize"):
        message = "22 queried objects (Banjo, Bench, Bowl, Broom, Camel, Cat, ...) have no "
        message += f"{predicate} atom; {predicate} is open world"
        assert [w for w in warnings if w.startswith(message)]


def test_kb_query_on_the_learned_model_warns_about_weight_and_size(
    affordance: tuple[Path, Path, Path],
) -> None:
    _, partial, kb = affordance
    with KnowledgeBase.open(kb) as opened:
        # the warnings come before any solving: a short run keeps the test fast
        result = opened.learner().query(
            [load_database(partial)], samples=40, burn_in=5, chains=2, seed=0
        )
    _open_world_warnings(result.diagnostics.warnings)


def test_infer_on_the_learned_model_warns_about_weight_and_size(
    affordance: tuple[Path, Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    learned, partial, _ = affordance
    capsys.readouterr()
    argv = ["infer", str(learned), "-e", str(partial), "-q", "HasAffordance", "--format", "json"]
    assert main([*argv, "--samples", "40", "--burn-in", "5", "--chains", "2", "--seed", "0"]) == 0
    captured = capsys.readouterr()
    _open_world_warnings(json.loads(captured.out)["diagnostics"]["warnings"])
    _open_world_warnings([line.removeprefix("warning: ") for line in captured.err.splitlines()])


@pytest.mark.parametrize(
    ("functional", "world", "taken"),
    [(True, "functional", "a functional block"), (False, "closed", "closed world")],
)
def test_objects_seen_with_and_without_the_property(
    functional: bool, world: str, taken: str
) -> None:
    """Box has its shape, Cup has none: a '!' block leaves Cup's shape unknown (averaged
    over), a plain predicate in the evidence is closed world (Cup has no shape)."""
    text = EVIDENCE + "Shape(Box, Round)\nColor(Box, Red)\n"
    result = _learner(functional).query(parse_database(text))
    expected = _brute_force(world)["Aff(Cup,Throw)"]
    assert result.probability("Aff(Cup,Throw)") == pytest.approx(expected, abs=1e-12)
    box = 1 / (1 + math.exp(-W_ROUND))  # Round given: only its formula depends on Aff
    assert result.probability("Aff(Box,Throw)") == pytest.approx(box, abs=1e-12)
    (warning,) = result.diagnostics.warnings
    assert warning.startswith(f"1 queried object (Cup) has no Shape atom; Shape is {taken}")


def test_infer_cli_world_option_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    model, evidence = tmp_path / "m.mln", tmp_path / "e.db"
    model.write_text(MODEL)
    evidence.write_text(EVIDENCE)
    base = ["infer", str(model), "-e", str(evidence), "-q", "Aff"]
    assert main([*base, "-cw", "Shape", "-ow", "Shape"]) == 1
    assert "'Shape' is given as both closed world and open world" in capsys.readouterr().err
    assert main([*base, "-cw", "Shap"]) == 1
    assert "did you mean 'Shape'?" in capsys.readouterr().err


def test_kb_query_json_has_warnings_and_what_was_averaged_over(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model, evidence, kb = tmp_path / "m.mln", tmp_path / "e.db", tmp_path / "robot.kb"
    model.write_text(MODEL)
    evidence.write_text(EVIDENCE)
    argv = ["kb", "init", str(kb), "--mln", str(model), "--query", "Aff"]
    assert main([*argv, "--functional", "Shape"]) == 0
    capsys.readouterr()
    query = ["kb", "query", str(kb), "-e", str(evidence), "--format", "json"]
    assert main([*query, "--explain", "Aff(Cup,Throw)"]) == 0
    payload = json.loads(capsys.readouterr().out)
    expected = _brute_force("functional")
    assert payload["marginals"]["Aff(Cup,Throw)"] == pytest.approx(expected["Aff(Cup,Throw)"])
    assert "Shape is a functional block" in payload["warnings"][0]
    (explanation,) = payload["explanations"]
    assert explanation["averaged_over"] == pytest.approx(
        {k: v for k, v in expected.items() if k.startswith("Shape")}
    )


def test_objects_the_evidence_says_nothing_about_are_not_warned_about() -> None:
    mln = parse_mln("object = {Cup}\n" + MODEL)
    result = infer(mln, [parse_database("")], query=["Aff"])
    assert result.diagnostics.warnings == ()
    described = infer(mln, [parse_database(EVIDENCE)], query=["Aff"])
    assert len(described.diagnostics.warnings) == 1


def test_links_of_a_model_written_formula_by_formula_equal_those_of_every_formula() -> None:
    from mlncla.inference.assumptions import _links
    from mlncla.model import MLN
    from mlncla.syntax import format_mln

    data = dataset_path("zhu2014")
    mln = parse_mln(format_mln(parse_mln((data / "affordance.mln").read_text()), expand=True))
    assert mln.skeleton_shapes  # the formulas share skeletons: most are skipped
    alone = MLN.from_templates(mln.signature, mln.templates)  # its own (equal) shapes
    one_by_one = set()
    for template in mln.templates:  # each formula on its own: no skeleton to share
        single = MLN.from_templates(mln.signature, [template])
        one_by_one |= _links(single, frozenset({"HasAffordance"}))
    assert _links(alone, frozenset({"HasAffordance"})) == one_by_one != set()
