"""Inference on a formula written without a weight: an error (as Alchemy), unless asked."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mlncla.cli import main
from mlncla.errors import InferenceError, MlnclaError
from mlncla.inference import infer
from mlncla.inference.engine import InferenceOptions
from mlncla.inference.unweighted import UnweightedFormulaError
from mlncla.learning import learn_weights
from mlncla.syntax import parse_database, parse_mln

MODEL = """person = {Anna, Bob}
Smokes(person)
Cancer(person)
1.5 Smokes(x)
Smokes(x) => Cancer(x)
!Cancer(x) v Smokes(x)
Cancer(x) => Smokes(x).
"""


def test_an_unweighted_formula_is_an_error_naming_it_and_its_line() -> None:
    mln = parse_mln(MODEL, path="m.mln")
    with pytest.raises(UnweightedFormulaError) as info:
        infer(mln, query=["Cancer"])
    error = info.value
    assert isinstance(error, InferenceError) and isinstance(error, MlnclaError)
    assert isinstance(error, ValueError)
    assert error.span is not None and (error.span.line, error.span.column) == (5, 1)
    assert str(error).startswith(
        "m.mln:5:1: formula 'Smokes(x) => Cancer(x)' has no weight (and 1 other formula); "
        "inference needs the weight of every soft formula"
    )
    assert "give it a weight" in str(error)
    assert "--unweighted-as-zero" in str(error)
    assert "InferenceOptions(unweighted_as_zero=True)" in str(error)
    with pytest.raises(UnweightedFormulaError):  # MAP as well
        infer(mln, query=["Cancer"], method="map")


def test_the_option_infers_with_weight_zero() -> None:
    mln = parse_mln(MODEL)
    zero = infer(mln, query=["Cancer", "Smokes"], options=InferenceOptions(unweighted_as_zero=True))
    # with both unweighted formulas dropped, only 1.5 Smokes(x) and the hard formula remain:
    # worlds (S, C) in {(0,0), (1,0), (1,1)} weighted 1, e^1.5, e^1.5
    e = np.exp(1.5)
    assert zero.probability("Cancer(Anna)") == pytest.approx(e / (1 + 2 * e), abs=1e-12)
    assert zero.probability("Smokes(Bob)") == pytest.approx(2 * e / (1 + 2 * e), abs=1e-12)


def test_weights_given_explicitly_or_learned_count_as_weights() -> None:
    mln = parse_mln(MODEL)
    assert infer(mln, query=["Cancer"], weights=np.array([1.5, 0.0, 0.0, 0.0])).atoms.size == 2
    assert infer(mln.with_weights(mln.weights), query=["Cancer"]).atoms.size == 2
    data = parse_database("Smokes(Anna)\nCancer(Anna)\n!Smokes(Bob)\n!Cancer(Bob)\n")
    learned = learn_weights(mln, [data], method="generative").mln
    assert learned.weights_given
    assert infer(learned, query=["Cancer"]).atoms.size == 2


def test_cli_refuses_and_accepts_with_the_flag(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = tmp_path / "m.mln"
    model.write_text(MODEL)
    assert main(["infer", str(model), "-q", "Cancer"]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"error: {model}:5:1: formula 'Smokes(x) => Cancer(x)' has no weight")
    assert main(["infer", str(model), "-q", "Cancer", "--unweighted-as-zero"]) == 0
    assert capsys.readouterr().out.startswith("Cancer(Anna) ")
