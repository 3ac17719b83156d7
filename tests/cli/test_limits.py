"""Limits that hold: the atom table is sized before it is allocated, and running out of
memory is an error message, not a traceback."""

from __future__ import annotations

import importlib
import time
from pathlib import Path

import numpy as np
import pytest

# The command's modules load before the clock starts: the 1 s bound is on the refusal.
import mlncla.cli.infer  # noqa: F401
from mlncla.cli import main

WIDE = (
    "t = {" + ", ".join(f"C{i}" for i in range(1000)) + "}\n"
    "R(t, t, t, t)\n"
    "S(t)\n"
    "1 R(a, b, c, d) => S(a)\n"
)
# the 1 s bounds hold on an otherwise idle machine
pytestmark = pytest.mark.timing

SMALL = "p = {A, B}\nS(p)\nC(p)\n1.5 !S(x) v C(x)\n"


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text)
    return path


def test_a_4_ary_predicate_over_1000_constants_is_refused_within_a_second(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = _write(tmp_path, "wide.mln", WIDE)
    started = time.perf_counter()
    status = main(["infer", str(model), "-q", "S"])
    elapsed = time.perf_counter() - started
    err = capsys.readouterr().err
    assert status == 1
    assert elapsed <= 1.0  # the bound: refused before anything is allocated
    assert "R(t,t,t,t)" in err
    assert "R(t,t,t,t) with 1,000^4 = 1,000,000,000,000 atoms" in err
    assert "931 GiB" in err
    assert "limit of 200,000,000" in err
    assert "--max-ground-atoms" in err
    assert "Traceback" not in err


def test_max_ground_atoms_is_an_option_of_infer(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = _write(tmp_path, "small.mln", SMALL)
    assert main(["infer", str(model), "-q", "C", "--max-ground-atoms", "3"]) == 1
    err = capsys.readouterr().err
    assert "4 ground atoms" in err and "limit of 3" in err
    assert main(["infer", str(model), "-q", "C", "--max-ground-atoms", "4"]) == 0


def test_max_ground_atoms_is_an_option_of_learn(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = _write(tmp_path, "small.mln", SMALL)
    train = _write(tmp_path, "train.db", "S(A)\nC(A)\n!S(B)\n!C(B)\n")
    args = ["learn", str(model), "-t", str(train), "-q", "C"]
    assert main([*args, "--max-ground-atoms", "3"]) == 1
    err = capsys.readouterr().err
    assert "limit of 3" in err and "--max-ground-atoms" in err
    assert main([*args, "--max-ground-atoms", "4"]) == 0


def test_max_ground_literals_bounds_generative_learning(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # one binding per clause pattern can change by a flip: 2 bindings x 2 literals
    model = _write(tmp_path, "small.mln", SMALL)
    train = _write(tmp_path, "train.db", "S(A)\nC(A)\n!S(B)\n!C(B)\n")
    args = ["learn", str(model), "-t", str(train), "-g"]
    assert main([*args, "--max-ground-literals", "3"]) == 1
    err = capsys.readouterr().err
    assert "generative learning would evaluate about 4 ground literals" in err
    assert "above the limit of 3" in err and "--max-ground-literals" in err
    assert main([*args, "--max-ground-literals", "4"]) == 0


def test_max_ground_atoms_is_an_option_of_kb_query(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = _write(tmp_path, "small.mln", SMALL)
    kb = tmp_path / "kb.sqlite"
    assert main(["kb", "init", str(kb), "--mln", str(model), "--query", "C"]) == 0
    evidence = _write(tmp_path, "test.db", "S(A)\n")
    args = ["kb", "query", str(kb), "-e", str(evidence), "-q", "C"]
    capsys.readouterr()
    assert main([*args, "--max-ground-atoms", "1"]) == 1
    err = capsys.readouterr().err
    assert "limit of 1 " in err and "--max-ground-atoms" in err
    assert main(args) == 0


def test_running_out_of_memory_is_an_error_not_a_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    grounding = importlib.import_module("mlncla.grounding.ground")

    def exhausted(*_args: object, **_kwargs: object) -> np.ndarray:
        raise MemoryError("Unable to allocate 12.0 GiB for an array")

    monkeypatch.setattr(grounding, "merge_factors", exhausted)
    model = _write(tmp_path, "small.mln", SMALL)
    assert main(["infer", str(model), "-q", "C"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: out of memory")
    assert "--max-ground-literals" in err  # the fix offered
    assert "Traceback" not in err


def test_a_memory_error_outside_the_library_guards_is_still_an_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def exhausted(*_args: object, **_kwargs: object) -> None:
        raise MemoryError

    monkeypatch.setattr(importlib.import_module("mlncla.cli.infer"), "load_mln", exhausted)
    model = _write(tmp_path, "small.mln", SMALL)
    assert main(["infer", str(model), "-q", "C"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: out of memory\nhint: ask for less")
