"""Learning runs with one BLAS thread unless asked otherwise."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from threadpoolctl import threadpool_info

from mlncla.cli import main
from mlncla.learning import learn_weights
from mlncla.learning.options import LearningOptions
from mlncla.options import OptionError
from mlncla.syntax import parse_database, parse_mln

MLN_TEXT = "p = {A, B, C, D}\nSmokes(p)\nCancer(p)\n0 Smokes(x)\n0 !Smokes(x) v Cancer(x)\n"
DB_TEXT = "Smokes(A)\nSmokes(B)\nCancer(A)\n!Cancer(C)\n"


def _blas_threads() -> set[int]:
    return {int(pool["num_threads"]) for pool in threadpool_info() if pool["user_api"] == "blas"}


def _threads_seen(**options: object) -> list[set[int]]:
    seen: list[set[int]] = []
    learn_weights(
        parse_mln(MLN_TEXT),
        [parse_database(DB_TEXT)],
        method="generative",
        progress=lambda iteration, value: seen.append(_blas_threads()),
        **options,
    )
    return seen


def test_the_optimizer_runs_with_one_blas_thread() -> None:
    seen = _threads_seen()
    assert seen and all(threads <= {1} for threads in seen)


def test_blas_loaded_during_learning_is_limited_too() -> None:
    # In a fresh process lbfgs imports scipy.optimize, and with it scipy's own OpenBLAS,
    # inside the limited block.
    code = (
        "import sys\n"
        "sys.path.insert(0, sys.argv[1])\n"
        "import test_threads as t\n"
        "assert 'scipy.optimize' not in sys.modules\n"
        "print(sorted(set().union(*t._threads_seen())))\n"
    )
    run = subprocess.run(
        [sys.executable, "-c", code, str(Path(__file__).parent)],
        capture_output=True,
        text=True,
        check=True,
    )
    assert run.stdout.strip() == "[1]"


def test_none_leaves_blas_as_it_is_configured() -> None:
    outside = _blas_threads()
    seen = _threads_seen(blas_threads=None)
    assert seen and all(threads == outside for threads in seen)
    assert _blas_threads() == outside  # and the limit is lifted after learning


def test_blas_threads_must_be_a_positive_integer() -> None:
    with pytest.raises(
        OptionError, match=r"LearningOptions\.blas_threads must be an integer >= 1 or None, got 0"
    ):
        LearningOptions(blas_threads=0)


def test_the_command_line_takes_the_thread_count(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "m.mln").write_text(MLN_TEXT)
    (tmp_path / "t.db").write_text(DB_TEXT)
    common = ["learn", str(tmp_path / "m.mln"), "-t", str(tmp_path / "t.db"), "-g"]
    assert main([*common, "--blas-threads", "0", "-o", str(tmp_path / "a.mln")]) == 0
    assert main([*common, "--blas-threads", "2", "-o", str(tmp_path / "b.mln")]) == 0
    assert (tmp_path / "a.mln").read_text() == (tmp_path / "b.mln").read_text()
    assert main([*common, "--blas-threads", "-1"]) == 1
    assert "LearningOptions.blas_threads must be an integer >= 1 or None, got -1" in (
        capsys.readouterr().err
    )
