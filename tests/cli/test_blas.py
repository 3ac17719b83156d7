"""One OpenBLAS thread set before numpy's import: when, and the same learned weights."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy
import pytest

from mlncla.cli import blas, main
from mlncla.datasets import dataset_path

NUMPY = numpy


@pytest.fixture
def fresh(monkeypatch: pytest.MonkeyPatch) -> None:
    """As before numpy's import, with the variable unset (restored afterwards)."""
    monkeypatch.delenv(blas.VARIABLE, raising=False)
    monkeypatch.delitem(sys.modules, "numpy")
    monkeypatch.setattr(blas, "_pinned", False)


@pytest.mark.parametrize(
    "argv",
    [
        ["learn", "m.mln", "-t", "t.db", "-g"],
        ["learn", "m.mln", "--blas-threads", "1"],
        ["learn", "m.mln", "--blas-threads=1"],
        ["learn", "m.mln", "--blas", " 1"],
    ],
)
def test_the_variable_is_set_when_one_thread_is_asked_for(
    fresh: None, argv: list[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    assert blas.pin_openblas(argv)
    assert os.environ[blas.VARIABLE] == "1"
    monkeypatch.setitem(sys.modules, "numpy", NUMPY)
    assert blas.pinned_openblas() is ("openblas" in _numpy_blas())


@pytest.mark.parametrize(
    "argv",
    [
        ["learn", "m.mln", "--blas-threads", "0"],
        ["learn", "m.mln", "--blas-threads=2"],
        ["learn", "m.mln", "--blas-t", "4"],
        ["learn", "m.mln", "--blas-threads"],
    ],
)
def test_another_count_leaves_the_environment_alone(fresh: None, argv: list[str]) -> None:
    assert not blas.pin_openblas(argv)
    assert blas.VARIABLE not in os.environ and not blas.pinned_openblas()


def test_a_users_setting_or_a_loaded_numpy_is_left_alone(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(blas, "_pinned", False)
    monkeypatch.setenv(blas.VARIABLE, "3")
    assert not blas.pin_openblas(["learn"])
    monkeypatch.delenv(blas.VARIABLE)
    assert "numpy" in sys.modules and not blas.pin_openblas(["learn"])
    assert blas.VARIABLE not in os.environ


def _numpy_blas() -> str:
    import numpy as np

    return str(np.__config__.CONFIG["Build Dependencies"]["blas"]["name"]).lower()


def test_the_command_learns_the_same_weights_as_with_threadpoolctl(tmp_path: Path) -> None:
    data = dataset_path("zhu2014")
    learn = ["learn", str(data / "affordance.mln"), "-t", str(data / "train.db")]
    learn += ["-q", "HasAffordance", "-g", "--max-iterations", "20"]
    assert main([*learn, "-o", str(tmp_path / "in_process.mln")]) == 0  # threadpoolctl
    environ = {k: v for k, v in os.environ.items() if k != blas.VARIABLE}
    subprocess.run(
        [sys.executable, "-m", "mlncla", *learn, "-o", str(tmp_path / "command.mln")],
        check=True,
        capture_output=True,
        env=environ,
    )
    command = (tmp_path / "command.mln").read_text()
    assert command == (tmp_path / "in_process.mln").read_text()
