"""docs/python-api.md runs as written: its robot example prints exactly the output the
page shows, and its error example raises exactly the error shown."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest

PAGE = Path(__file__).parents[2] / "docs" / "python-api.md"


def _blocks(kind: str) -> list[str]:
    return re.findall(rf"```{kind}\n(.*?)```", PAGE.read_text(encoding="utf-8"), re.DOTALL)


def test_the_robot_example_prints_what_the_page_shows(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    code = _blocks("python")[0]
    shown = _blocks("text")[0]
    monkeypatch.chdir(tmp_path)  # the example creates robot.kb where it runs
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        exec(compile(code, str(PAGE), "exec"), {"__name__": "robot_example"})
    assert printed.getvalue() == shown
    assert (tmp_path / "robot.kb").is_file()


def test_the_bare_string_error_is_the_one_shown() -> None:
    block = next(b for b in _blocks("text") if b.startswith(">>> "))
    first, *expected = block.rstrip("\n").split("\n")
    from mlncla.knowledge import LearnerConfig

    with pytest.raises(Exception) as caught:
        eval(first.removeprefix(">>> "), {"LearnerConfig": LearnerConfig})
    error = caught.value
    name = f"{type(error).__module__}.{type(error).__qualname__}"
    assert f"{name}: {error}".split("\n") == expected
