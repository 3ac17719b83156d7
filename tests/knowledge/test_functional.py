"""Functional (exactly-one) properties through the knowledge base: found, stored, changed,
enforced."""

from __future__ import annotations

from pathlib import Path

import pytest

from mlncla.cli import main
from mlncla.errors import (
    BlockConstraintError,
    DeclarationError,
    SemanticError,
    UndeclaredPredicateError,
)
from mlncla.knowledge import CumulativeLearner, LearnerConfig
from mlncla.knowledge.functional import (
    check_step_blocks,
    declare_functional,
    functional_arguments,
)
from mlncla.store import KnowledgeBase
from mlncla.syntax import load_database, load_mln, parse_database, parse_mln

MODEL = """
Shape(object, shape)
Color(object, color)
Aff(object, action)
Shape(o, +s) => Aff(o, +a)
Color(o, +c) => Aff(o, +a)
"""
STEP = "Shape(Ball, Round)\nColor(Ball, Red)\nAff(Ball, Throw)\nShape(Box, Square)\n"


def _blocks(signature: object) -> dict[str, int]:
    return {p.name: p.block for p in signature.predicates if p.block is not None}  # type: ignore[attr-defined]


def test_auto_finds_weight_and_size_on_the_bundled_data(zhu2014: Path) -> None:
    mln = load_mln(zhu2014 / "affordance.mln")
    found = functional_arguments(mln.signature, [load_database(zhu2014 / "train.db")])
    assert found == {"HasWeight": 1, "HasSize": 1}


def test_cli_init_functional_auto_declares_them(
    tmp_path: Path, zhu2014: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    kb = tmp_path / "robot.kb"
    argv = ["kb", "init", str(kb), "--mln", str(zhu2014 / "affordance.mln")]
    argv += ["--query", "HasAffordance", "--db", str(zhu2014 / "train.db")]
    assert main([*argv, "--functional", "auto"]) == 0
    out = capsys.readouterr().out
    assert "functional: HasWeight(object, weight!), HasSize(object, size!)" in out
    assert "step 1:" in out
    with KnowledgeBase.open(kb) as opened:
        assert _blocks(opened.knowledge().signature) == {"HasWeight": 1, "HasSize": 1}
    assert main(["kb", "show", str(kb)]) == 0
    shown = capsys.readouterr().out
    assert "HasWeight(object, weight!)  (functional)" in shown
    assert "IsA(object, category)\n" in shown


def test_functional_none_keeps_the_declarations_as_written() -> None:
    mln = parse_mln("Outcome(throw, face!)\nHasSize(object, size)")
    assert declare_functional(mln, "none") is mln
    assert _blocks(declare_functional(mln, ["HasSize"]).signature) == {"Outcome": 1, "HasSize": 1}


@pytest.mark.parametrize(
    ("spec", "error", "message"),
    [
        ("auto", SemanticError, "--functional auto finds functional properties in the initial"),
        (["HasSise"], UndeclaredPredicateError, "did you mean 'HasSize'?"),
        (["Red"], SemanticError, "'Red(object)' has one argument"),
    ],
)
def test_bad_functional_specs(spec: object, error: type[Exception], message: str) -> None:
    mln = parse_mln("HasSize(object, size)\nRed(object)")
    with pytest.raises(error, match=message.replace("(", r"\(").replace(")", r"\)")):
        declare_functional(mln, spec)  # type: ignore[arg-type]


def test_a_step_can_make_a_property_functional_and_back() -> None:
    learner = CumulativeLearner.from_mln(parse_mln(MODEL), LearnerConfig(query=("Aff",)))
    learner.learn(evidence=parse_database(STEP))
    signature = learner.knowledge.signature
    step = parse_mln("Shape(object, shape!)\n", signature=signature)
    report = learner.learn(step, parse_database("Shape(Cup, Round)\nAff(Cup, Throw)"))
    assert report.declarations_changed == ("Shape(object, shape) -> Shape(object, shape!)",)
    assert _blocks(learner.knowledge.signature) == {"Shape": 1}
    assert "declarations changed: Shape(object, shape) -> Shape(object, shape!)" in (
        report.summary()
    )
    back = parse_mln("Shape(object, shape)\n", signature=learner.knowledge.signature)
    report = learner.learn(back)
    assert report.declarations_changed == ("Shape(object, shape!) -> Shape(object, shape)",)
    assert _blocks(learner.knowledge.signature) == {}


def test_a_step_may_not_change_argument_types() -> None:
    learner = CumulativeLearner.from_mln(parse_mln(MODEL), LearnerConfig(query=("Aff",)))
    with pytest.raises(DeclarationError, match="'Shape' is declared again differently"):
        parse_mln("Shape(object, color!)\n", signature=learner.knowledge.signature)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "Shape(Cup, Round)\nShape(Cup, Square)\nAff(Cup, Throw)",
            "Shape(Cup,Round) and Shape(Cup,Square) are both true",
        ),
        (
            "Color(Cup, Red)\nAff(Cup, Throw)\nShape(Mug, Round)",
            "1 block(s) of functional Shape(object, shape!) have no true value in the step's "
            "evidence, which is closed world: Cup",
        ),
        (
            "!Shape(Cup, Round)\n!Shape(Cup, Square)\nAff(Cup, Throw)",
            "have no true value in the step's evidence, which is closed world: Cup",
        ),
    ],
)
def test_block_violations_name_the_atoms(text: str, message: str) -> None:
    mln = parse_mln(MODEL.replace("Shape(object, shape)", "Shape(object, shape!)"))
    signature = mln.signature.with_constants({"shape": ["Round", "Square"]})
    with pytest.raises(BlockConstraintError, match=message.replace("(", r"\(").replace(")", r"\)")):
        check_step_blocks(signature, [parse_database(text)])


def _files(path: Path) -> dict[str, bytes]:
    """The KB and its write-ahead log (the -shm index changes on reads, by design)."""
    return {
        p.name: p.read_bytes() for p in path.parent.glob(path.name + "*") if "-shm" not in p.name
    }


def test_a_block_violating_step_changes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = tmp_path / "m.mln"
    model.write_text(MODEL)
    first = tmp_path / "first.db"
    first.write_text(STEP)
    bad = tmp_path / "bad.db"
    bad.write_text("Shape(Cup, Round)\nShape(Cup, Square)\nAff(Cup, Throw)\n")
    kb = tmp_path / "robot.kb"
    argv = ["kb", "init", str(kb), "--mln", str(model), "--query", "Aff", "--db", str(first)]
    assert main([*argv, "--functional", "Shape"]) == 0
    capsys.readouterr()
    before = _files(kb)
    assert main(["kb", "learn", str(kb), "--db", str(bad)]) == 1
    err = capsys.readouterr().err
    assert f"error: {bad}:2:1: Shape(Cup,Round) and Shape(Cup,Square) are both true" in err
    assert _files(kb) == before


def test_blocks_survive_step_export_and_undo(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = tmp_path / "m.mln"
    model.write_text(MODEL)
    first = tmp_path / "first.db"
    first.write_text(STEP)
    kb = tmp_path / "robot.kb"
    argv = ["kb", "init", str(kb), "--mln", str(model), "--query", "Aff", "--db", str(first)]
    assert main([*argv, "--functional", "Shape"]) == 0
    second = tmp_path / "second.db"
    second.write_text("Shape(Cup, Round)\nColor(Cup, Blue)\nAff(Cup, Roll)\n")
    assert main(["kb", "learn", str(kb), "--db", str(second)]) == 0
    for fmt in ("mln", "json"):
        out = tmp_path / f"export.{fmt}"
        assert main(["kb", "export", str(kb), "-o", str(out), "--format", fmt]) == 0
    assert _blocks(load_mln(tmp_path / "export.mln").signature) == {"Shape": 1}
    assert '"Shape(object, shape!)"' in (tmp_path / "export.json").read_text()
    assert main(["kb", "undo", str(kb), "--to", "0"]) == 0
    with KnowledgeBase.open(kb) as opened:
        assert opened.step == 3
        assert _blocks(opened.knowledge().signature) == {"Shape": 1}
        assert _blocks(opened.knowledge(2).signature) == {"Shape": 1}
    capsys.readouterr()
