from __future__ import annotations

from pathlib import Path

import pytest

from mlncla.cli import main
from mlncla.syntax import load_mln
from tests.conftest import GOLDEN

CASE = GOLDEN / "learn_discriminative_implication"


def test_learn_writes_an_mln_that_reads_back(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "learned.mln"
    args = ["learn", str(CASE / "model.mln"), "-t", str(CASE / "train.db"), "-q", "B"]
    assert main([*args, "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert "discriminative learning with pscg: 1 weights" in err and "converged" in err
    learned = load_mln(out)
    assert learned.weights[0] == pytest.approx(1.07793605, abs=1e-4)
    assert out.read_text().splitlines()[-1].endswith(" A(o) => B(o)")


def test_generative_learning_to_stdout(capsys: pytest.CaptureFixture[str], zhu2014: Path) -> None:
    args = ["learn", str(zhu2014 / "affordance.mln"), "-t", str(zhu2014 / "train.db")]
    assert main([*args, "--method", "generative", "--add-unit-clauses"]) == 0
    out = capsys.readouterr().out
    assert out.count("=> HasAffordance(o, ") == 22 * 15 + 33 * 15 + 4 * 15 + 3 * 15
    assert "HasAffordance(a1, a2)" in out


def test_bad_training_data_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    db = tmp_path / "bad.db"
    db.write_text("A(O1)\nC(O2)\n")
    assert main(["learn", str(CASE / "model.mln"), "-t", str(db), "-q", "B"]) == 1
    assert "bad.db:2:1: predicate 'C' is not declared" in capsys.readouterr().err
