"""No silent non-convergence: warnings and one summary by default, an error with strict."""

from __future__ import annotations

import numpy as np
import pytest

from mlncla.errors import ConvergenceError, MlnclaError
from mlncla.inference import infer
from mlncla.inference.convergence import RHAT_LIMIT, Unconverged, check_convergence
from mlncla.inference.engine import InferenceOptions
from mlncla.options import OptionError
from mlncla.syntax import parse_mln

# Two clusters of 12 atoms each, every pair tied by weight-12 implications: a single-site
# Gibbs flip against 11 such clauses is taken with probability about e^-132, so each
# chain stays in the all-true or all-false state it starts near, and chains started
# apart disagree (split-R-hat in the tens). Enumeration and elimination are switched off
# so that the clusters are sampled.
COUPLED = """t = {A1, A2, A3, A4, A5, A6, A7, A8, A9, A10, A11, A12}
P(t)
Q(t)
12 !P(x) v P(y)
12 !Q(x) v Q(y)
"""
STUCK = {
    "method": "gibbs",
    "samples": 200,
    "burn_in": 10,
    "seed": 1,
    "exact_max_atoms": 0,
    "exact_max_table": 0,
}


def test_strict_makes_a_component_that_did_not_converge_an_error() -> None:
    mln = parse_mln(COUPLED)
    with pytest.raises(ConvergenceError) as info:
        infer(mln, query=["P", "Q"], options=InferenceOptions(strict=True, **STUCK))
    error = info.value
    assert isinstance(error, MlnclaError) and isinstance(error, RuntimeError)
    assert error.message.startswith("inference has not converged: 2 sampled components;")
    assert "the worst has 12 atoms, split R-hat" in error.message
    assert error.hint is not None and "--samples" in error.hint
    assert "--method mcsat" in error.hint and "--exact-max-table" in error.hint
    assert "--method tempering (parallel tempering)" in error.hint


def test_by_default_the_warnings_end_with_one_summary_naming_the_worst() -> None:
    result = infer(parse_mln(COUPLED), query=["P"], **STUCK)
    warnings = result.diagnostics.warnings
    assert sum(w.startswith("not converged:") for w in warnings) == 1
    summary = warnings[-1]
    assert summary.startswith("not converged: 1 sampled component; the worst has 12 atoms")
    rhat = float(summary.split("split R-hat ")[1].split(" ")[0])
    worst = float(np.nanmax(result.diagnostics.rhat))
    assert rhat > RHAT_LIMIT and rhat == pytest.approx(worst, abs=0.005)
    assert " at P(A" in summary
    assert "more samples and burn-in" in summary and "--method mcsat" in summary


def test_a_converged_model_passes_strict_without_a_summary() -> None:
    mln = parse_mln("t = {A, B, C}\nP(t)\n1 P(x)\n0.5 P(x) ^ P(y)\n")
    options = {**STUCK, "samples": 400, "seed": 2}
    result = infer(mln, query=["P"], strict=True, **options)
    assert result.diagnostics.warnings == ()
    assert float(np.nanmax(result.diagnostics.rhat)) <= RHAT_LIMIT


def test_sample_sat_failures_alone_are_not_converged() -> None:
    summary = check_convergence([], 7, strict=False, exact_max_table=1 << 22)
    assert summary == [
        "not converged: 7 SampleSAT steps could not keep every constraint; "
        "use more samples and burn-in (--samples, --burn-in)"
    ]
    with pytest.raises(ConvergenceError, match="inference has not converged: 7 SampleSAT"):
        check_convergence([], 7, strict=True, exact_max_table=1 << 22)


def test_the_advice_names_the_table_elimination_needs() -> None:
    worst = Unconverged("mcsat", 40, 3.0, "P(A)")
    (summary,) = check_convergence([worst], 2, strict=False, exact_max_table=16, needed_table=64)
    assert summary.startswith(
        "not converged: 1 sampled component; the worst has 40 atoms, split R-hat 3.00 at "
        "P(A), and 2 SampleSAT steps cut short;"
    )
    assert "--method mcsat" not in summary  # it was MC-SAT already
    assert summary.endswith("or --exact-max-table 64 so that elimination can solve it exactly")
    # beyond what the options allow: no such advice
    (summary,) = check_convergence(
        [worst], 0, strict=False, exact_max_table=16, needed_table=1 << 40
    )
    assert "--exact-max-table" not in summary


def test_strict_must_be_a_flag() -> None:
    with pytest.raises(OptionError, match="strict"):
        InferenceOptions(strict="yes")  # type: ignore[arg-type]
