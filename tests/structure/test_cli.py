"""``mlncla learn-structure``: writes an Alchemy-readable MLN and a summary."""

from __future__ import annotations

from pathlib import Path

import pytest

from mlncla.cli import main
from mlncla.syntax import load_mln

MODEL = "Smokes(person)\nCancer(person)\n"
PEOPLE = {"Anna": (1, 1), "Bob": (1, 1), "Chris": (1, 1), "Dan": (1, 0)}
PEOPLE |= {"Eve": (0, 0), "Fay": (0, 1), "Gus": (0, 0), "Hal": (0, 0)}


def _files(tmp_path: Path) -> tuple[Path, Path]:
    model = tmp_path / "model.mln"
    model.write_text(MODEL)
    db = tmp_path / "train.db"
    db.write_text(
        "".join(
            f"{'' if s else '!'}Smokes({p})\n{'' if c else '!'}Cancer({p})\n"
            for p, (s, c) in PEOPLE.items()
        )
    )
    return model, db


def test_learn_structure_writes_the_learned_mln(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model, db = _files(tmp_path)
    out = tmp_path / "learned.mln"
    args = ["learn-structure", str(model), "-t", str(db), "-o", str(out), "--beam-size", "3"]
    assert main([*args, "--penalty", "0.01", "--max-vars", "2", "--max-literals", "3"]) == 0
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("structure search: 1 clause added in ")
    assert "gain  weight  clause" in captured.err
    assert "!Smokes(p) v Cancer(p)" in captured.err
    learned = load_mln(out)
    assert learned.templates[-1].weight == pytest.approx(2.19, abs=0.01)
    assert out.read_text().splitlines()[-1].endswith(" !Smokes(p) v Cancer(p)")


def test_learn_structure_to_stdout(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    model, db = _files(tmp_path)
    assert main(["learn-structure", str(model), "-t", str(db), "-q", "Cancer"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("Smokes(person)\nCancer(person)\n")
    assert "Cancer(a1)" in out and "Smokes(a1)" not in out  # units of the query only


def test_bad_option_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    model, db = _files(tmp_path)
    assert main(["learn-structure", str(model), "-t", str(db), "--beam-size", "0"]) == 1
    assert (
        "error: StructureOptions.beam_size must be an integer >= 1, got 0"
        in capsys.readouterr().err
    )
    assert main(["learn-structure", str(model), "-t", str(db), "--predicates", "Smoke"]) == 1
    assert "did you mean 'Smokes'?" in capsys.readouterr().err


def test_learn_structure_discriminative(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    model = tmp_path / "fruit.mln"
    model.write_text("colour = {Red, Green}\nHasColour(object, colour)\nRipe(object)\n")
    db = tmp_path / "fruit.db"
    db.write_text(
        "".join(
            # Red is ripe, green is not, but every fifth fruit
            f"HasColour(F{k}, {'Red' if k % 2 else 'Green'})\n"
            f"{'' if (k % 2) != (k % 5 == 0) else '!'}Ripe(F{k})\n"
            for k in range(20)
        )
    )
    args = ["learn-structure", str(model), "-t", str(db), "--discriminative", "--folds", "3"]
    assert main([*args, "-q", "Ripe", "--seed", "1", "--max-scored", "100"]) == 0
    captured = capsys.readouterr()
    assert captured.err.startswith("discriminative structure search: 1 template added in ")
    assert "HasColour(o, +c) v Ripe(o)  (2 formulas, largest |weight|)" in captured.err
    assert "HasColour(o, Red)" in captured.out  # the template, expanded
    assert main(args) == 1
    assert "error: discriminative structure learning needs query predicates" in (
        capsys.readouterr().err
    )
