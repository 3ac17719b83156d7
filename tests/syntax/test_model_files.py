"""load_mln imports the parser only for a file that is neither in the model cache nor
made of plain lines."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from mlncla.errors import InputFileError, MlnSyntaxError
from mlncla.syntax import load_mln, parse_mln, save_mln

LOAD = (
    "import sys\n"
    "from mlncla.syntax import load_mln\n"
    "mln = load_mln(sys.argv[1])\n"
    "if len(sys.argv) > 2:\n"
    "    from mlncla.syntax import save_mln\n"
    "    save_mln(mln, sys.argv[1])\n"
    "print(len(mln), 'lark' in sys.modules)\n"
)


def _load_in_a_fresh_process(
    path: Path, env: dict[str, str] | None = None, *, save: bool = False
) -> str:
    run = subprocess.run(
        [sys.executable, "-c", LOAD, str(path), *(["save"] if save else [])],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, **(env or {})},
    )
    return run.stdout.strip()


def test_a_cached_model_loads_without_the_parser(tmp_path: Path) -> None:
    path = tmp_path / "m.mln"
    save_mln(parse_mln("p = {A, B}\nS(p)\nC(p)\n1.5 !S(x) v C(x)\n0.5 S(x)\n"), path)
    assert _load_in_a_fresh_process(path) == "2 False"
    assert _load_in_a_fresh_process(path, save=True) == "2 False"  # the same text: a hit
    assert load_mln(path) == parse_mln(path.read_text())


def test_a_model_not_in_the_cache_is_parsed(tmp_path: Path) -> None:
    path = tmp_path / "m.mln"
    path.write_text("p = {A}\nS(p)\nR(p)\n1 EXIST y R(y)\n")
    assert _load_in_a_fresh_process(path, {"MLNCLA_MODEL_CACHE": "0"}) == "1 True"


def test_a_plain_model_not_in_the_cache_is_read_without_the_parser(tmp_path: Path) -> None:
    path = tmp_path / "m.mln"
    path.write_text("p = {A}\nS(p)\n1 S(x)\n")
    assert _load_in_a_fresh_process(path, {"MLNCLA_MODEL_CACHE": "0"}) == "1 False"


def test_errors_are_the_parser_s(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match="file not found"):
        load_mln(tmp_path / "missing.mln")
    bad = tmp_path / "bad.mln"
    bad.write_text("S(p\n")
    with pytest.raises(MlnSyntaxError, match=r"bad.mln:1:4"):
        load_mln(bad)
