"""``mlncla infer --strict``: exit status 3 (and a JSON error) when sampling did not converge."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mlncla.cli import main
from tests.cli.test_infer import ARGS
from tests.inference.test_convergence import COUPLED

STUCK = "--method gibbs --samples 200 --burn-in 10 --seed 1 --exact-max-atoms 0 --exact-max-table 0"


@pytest.fixture
def coupled(tmp_path: Path) -> list[str]:
    model = tmp_path / "coupled.mln"
    model.write_text(COUPLED)
    return [str(model), "-q", "P,Q", *STUCK.split()]


def test_strict_exits_3_with_the_error(
    coupled: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["infer", *coupled, "--strict"]) == 3
    out, err = capsys.readouterr()
    assert out == ""
    assert err.startswith("error: inference has not converged: 2 sampled components;")
    assert "\nhint: use more samples and burn-in" in err


def test_strict_json_error(coupled: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["infer", *coupled, "--strict", "--format", "json"]) == 3
    out, err = capsys.readouterr()
    body = json.loads(out)
    assert body["error"] == "ConvergenceError"
    assert body["message"].startswith("inference has not converged")
    assert "--exact-max-table" in body["hint"]
    assert err == f"error: {body['text']}\n"


def test_default_prints_the_summary_and_exits_0(
    coupled: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["infer", *coupled]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("P(A1) ")
    lines = err.splitlines()
    summary = [line for line in lines if line.startswith("warning: not converged:")]
    assert len(summary) == 1 and summary[0] == lines[-1]
    assert "the worst has 12 atoms, split R-hat" in summary[0]


def test_a_converged_model_passes_strict(capsys: pytest.CaptureFixture[str]) -> None:
    args = [*ARGS, "--method", "gibbs", "--chains", "2", "--samples", "400", "--seed", "1"]
    assert main(["infer", *args, "--strict"]) == 0
    out, err = capsys.readouterr()
    assert out and "not converged" not in err
