from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from mlncla.cli import main
from tests.conftest import GOLDEN


def test_check_affordance_summary(zhu2014: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status = main(["check", str(zhu2014 / "affordance.mln"), str(zhu2014 / "train.db")])
    out = capsys.readouterr().out
    assert status == 0
    assert "formulas: 5 templates -> 1,414 formulas" in out
    assert "  object          40  open, 40 from evidence" in out
    assert "  HasAffordance           170        0        0" in out
    assert out.rstrip().endswith("ok")


def test_check_json(zhu2014: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status = main(
        ["check", str(zhu2014 / "affordance.mln"), str(zhu2014 / "test.db"), "--format", "json"]
    )
    summary = json.loads(capsys.readouterr().out)
    assert status == 0
    assert summary["formulas"] == 1414
    assert [t["formulas"] for t in summary["templates"]] == [330, 495, 60, 45, 484]
    sizes = {d["name"]: d["size"] for d in summary["domains"]}
    assert sizes == {
        "category": 22,
        "attribute": 33,
        "weight": 4,
        "size": 3,
        "affordance": 15,
        "object": 22,
    }
    assert summary["evidence"]["atoms_per_predicate"]["IsA"] == {
        "true": 54,
        "false": 0,
        "unknown": 0,
    }


def test_check_query_predicates_are_open_world(capsys: pytest.CaptureFixture[str]) -> None:
    case = GOLDEN / "smokers"
    argv = ["check", str(case / "model.mln"), str(case / "evidence.db"), "--format", "json"]
    main([*argv, "-q", "Smokes,Cancer"])
    worlds = {p["name"]: p["world"] for p in json.loads(capsys.readouterr().out)["predicates"]}
    assert worlds == {"Smokes": "open", "Cancer": "open", "Friends": "closed"}


def test_check_bad_input_exits_1_without_traceback(capsys: pytest.CaptureFixture[str]) -> None:
    case = GOLDEN / "undeclared_predicate"
    status = main(["check", str(case / "model.mln"), str(case / "evidence.db")])
    err = capsys.readouterr().err
    assert status == 1
    assert "evidence.db:1:1: predicate 'Smoke' is not declared; did you mean 'Smokes'?" in err
    assert "Traceback" not in err


def test_console_script_runs_as_module(tmp_path: Path) -> None:
    bad = tmp_path / "bad.mln"
    bad.write_text("t = {A}\nP(t)\n1.0 P(x) ^\n")
    result = subprocess.run(
        [sys.executable, "-m", "mlncla", "check", str(bad)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 1
    assert "bad.mln:" in result.stderr
    assert "Traceback" not in result.stderr
