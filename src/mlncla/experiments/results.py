"""Experiment results on disk: ``results.json`` (everything) and CSV tables."""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mlncla.errors import InputFileError

__all__ = ["load_results", "write_results"]


def _csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    if not rows:
        path.write_text("")
        return
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def write_results(folder: Path, results: dict[str, Any]) -> list[Path]:
    """Write ``results.json``, ``runs.csv``, ``summary.csv`` (and CLL, pair, time and
    memory tables if any)."""
    folder.mkdir(parents=True, exist_ok=True)
    written = [folder / "results.json"]
    written[0].write_text(json.dumps(results, indent=1) + "\n")
    names = ("runs", "summary", "cll_summary", "pairs", "pair_summary", "time_summary")
    for name in (*names, "memory_summary"):
        rows = results.get(name)
        if rows:
            path = folder / f"{name}.csv"
            _csv(path, rows)
            written.append(path)
    return written


def load_results(folder: Path) -> dict[str, Any]:
    path = folder / "results.json" if folder.is_dir() else folder
    try:
        data: dict[str, Any] = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputFileError(
            f"no experiment results at {path}",
            hint="run 'mlncla experiment constants|formulas|marginals --out DIR' first",
        ) from None
    return data
