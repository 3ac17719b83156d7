"""docs/results.md points only at data and figures that are there."""

from __future__ import annotations

import re
from pathlib import Path

DOCS = Path(__file__).resolve().parents[2] / "docs"


def _references(pattern: str) -> set[str]:
    return set(re.findall(pattern, (DOCS / "results.md").read_text(encoding="utf-8")))


def test_every_data_file_named_is_there() -> None:
    named = _references(r"data/[A-Za-z0-9_*]+\.csv")
    assert named, "results.md names no data file"
    missing = sorted(name for name in named if not list(DOCS.glob(name)))
    assert not missing, f"results.md names data that docs/ lacks: {missing}"


def test_every_figure_shown_is_there() -> None:
    shown = _references(r"\]\((figures/[^)]+)\)")
    assert shown, "results.md shows no figure"
    assert sorted(name for name in shown if not (DOCS / name).is_file()) == []
