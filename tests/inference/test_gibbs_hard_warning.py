"""``method="gibbs"`` on a component with hard or near-deterministic couplings warns: a
single-site sampler can freeze there and print a wrong marginal with confidence."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from mlncla.cli import main
from mlncla.inference import infer
from mlncla.inference.engine import NEAR_DETERMINISTIC_WEIGHT
from mlncla.syntax import parse_database, parse_mln

PEOPLE = [f"P{i}" for i in range(8)]
CHAIN = "".join(f"Next({a},{b})\n" for a, b in itertools.pairwise(PEOPLE))


def _model(coupling: str) -> str:
    return (
        "person = {" + ", ".join(PEOPLE) + "}\n"
        "Smokes(person)\nNext(person, person)\n"
        f"{coupling}\n"
        "-3 Smokes(x)\n"
    )


HARD = _model("Smokes(x) ^ Next(x, y) => Smokes(y).")
STRONG = _model(f"{NEAR_DETERMINISTIC_WEIGHT} Smokes(x) ^ Next(x, y) => Smokes(y)")
SOFT = _model("1 Smokes(x) ^ Next(x, y) => Smokes(y)")


def _run(text: str, method: str) -> tuple[str, ...]:
    mln = parse_mln(text)
    db = parse_database(CHAIN)
    result = infer(mln, [db], query=["Smokes"], method=method, samples=200, burn_in=20, seed=3)
    return result.diagnostics.warnings


def _advice(warnings: tuple[str, ...]) -> list[str]:
    return [w for w in warnings if "single-site Gibbs" in w]


@pytest.mark.parametrize("text", [HARD, STRONG])
def test_gibbs_on_a_hard_or_strongly_coupled_component_warns(text: str) -> None:
    (message,) = _advice(_run(text, "gibbs"))
    assert "a component of 8 atoms" in message
    assert "Smokes(P" in message  # an example atom
    assert "--method mcsat" in message and "auto" in message


def test_hard_clauses_are_named_as_such() -> None:
    (message,) = _advice(_run(HARD, "gibbs"))
    assert "hard clauses" in message
    (message,) = _advice(_run(STRONG, "gibbs"))
    assert f"|w| >= {NEAR_DETERMINISTIC_WEIGHT:g}" in message


EQUIVALENT = _model("Smokes(x) ^ Next(x, y) => Smokes(y).\nSmokes(y) ^ Next(x, y) => Smokes(x).")


@pytest.mark.parametrize("seed", range(4))
def test_a_frozen_chain_is_wrong_and_only_the_warning_says_so(seed: int) -> None:
    # The hard clauses allow two worlds, all smoke or none (with -3 per smoker, exact
    # P = 1 / (1 + e^24) = 3.8e-11 per atom); no single flip leads from one to the
    # other, so a Gibbs chain stays in the world it starts in and reports 0 or 1 (1 for
    # seeds 2 and 3). One chain gives split-R-hat nothing to compare: the advice is the
    # only warning.
    mln = parse_mln(EQUIVALENT)
    db = parse_database(CHAIN)
    exact = infer(mln, [db], query=["Smokes"], method="exact").probabilities
    assert exact == pytest.approx(1 / (1 + np.exp(24.0)), rel=1e-9)
    result = infer(mln, [db], query=["Smokes"], method="gibbs", chains=1, seed=seed)
    assert set(result.probabilities.tolist()) <= {0.0, 1.0}
    (message,) = result.diagnostics.warnings
    assert message == _advice(result.diagnostics.warnings)[0]


@pytest.mark.parametrize("method", ["auto", "mcsat"])
def test_the_samplers_meant_for_hard_clauses_do_not_warn(method: str) -> None:
    assert _advice(_run(HARD, method)) == []


def test_gibbs_on_weak_couplings_does_not_warn() -> None:
    assert _advice(_run(SOFT, "gibbs")) == []


def test_the_cli_prints_the_warning_and_puts_it_in_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = tmp_path / "chain.mln"
    model.write_text(HARD)
    evidence = tmp_path / "chain.db"
    evidence.write_text(CHAIN)
    args = ["infer", str(model), "-e", str(evidence), "-q", "Smokes", "--method", "gibbs"]
    args += ["--samples", "200", "--burn-in", "20", "--seed", "3"]
    assert main(args) == 0
    err = capsys.readouterr().err
    assert "warning: gibbs: a component of 8 atoms has hard clauses" in err
    out = tmp_path / "out.json"
    assert main([*args, "--format", "json", "-o", str(out)]) == 0
    warnings = json.loads(out.read_text())["diagnostics"]["warnings"]
    assert _advice(tuple(warnings))
