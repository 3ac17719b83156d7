"""Progress bars: shown on a terminal only; a wait for the kernels' build shows its own."""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import pytest

from mlncla.cli.progress import kernel_build_bar, progress_bar
from mlncla.inference import kernel_build


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_bar_is_drawn_on_a_terminal_and_not_in_a_file(monkeypatch: pytest.MonkeyPatch) -> None:
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    with progress_bar("sampling") as update:
        update(3, 10, note="chain 1")
    assert "sampling" in terminal.getvalue() and "3/10" in terminal.getvalue()
    assert "chain 1" in terminal.getvalue()
    plain = io.StringIO()
    monkeypatch.setattr(sys, "stderr", plain)
    with progress_bar("sampling") as update:
        update(3, 10)
    assert plain.getvalue() == ""


def test_the_kernel_build_bar_shows_the_build_status_while_in_its_block(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    (tmp_path / kernel_build.STATUS_NAME).write_text(json.dumps({"steps_done": 2, "steps": 6}))
    with kernel_build_bar():
        kernel_build.report_progress(tmp_path)
    shown = terminal.getvalue()
    assert "compiling the sampling kernels" in shown and "2/6 " in shown
    kernel_build.report_progress(tmp_path)  # after the block: nothing more is drawn
    assert terminal.getvalue() == shown
