"""Experiment results on disk: ``results.json`` (everything) and CSV tables."""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mlncla.errors import InputFileError

__all__ = ["MARGINAL_TABLES", "load_results", "write_results"]

# how the marginals move (experiments.trajectories), one CSV each
MARGINAL_TABLES = (
    "pair_volatility",
    "volatility_by_pair",
    "volatility_paired",
    "change_by_step",
    "crossing_summary",
)


def _csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    if not rows:
        path.write_text("")
        return
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def write_results(folder: Path, results: dict[str, Any]) -> list[Path]:
    """Write ``results.json``, ``runs.csv``, ``summary.csv``, ``paired.csv`` (and CLL, pair,
    marginal-change, time and memory tables, each summary with its paired table, if any)."""
    folder.mkdir(parents=True, exist_ok=True)
    written = [folder / "results.json"]
    written[0].write_text(json.dumps(results, indent=1) + "\n")
    tables = ("runs", "summary", "cll_summary", "paired", "pairs", "pair_summary", *MARGINAL_TABLES)
    timing = ("time_summary", "time_paired", "cpu_summary", "cpu_paired")
    for name in (*tables, "cll_paired", *timing, "memory_summary", "memory_paired"):
        rows = results.get(name)
        if rows:
            path = folder / f"{name}.csv"
            _csv(path, rows)
            written.append(path)
    return written


def load_results(folder: Path) -> dict[str, Any]:
    """The saved results of an experiment: ``folder/results.json``, or ``folder`` itself when it is
    a file.

    Raises
    ------
    InputFileError
        If there is no such file.
    """
    path = folder / "results.json" if folder.is_dir() else folder
    try:
        data: dict[str, Any] = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputFileError(
            f"no experiment results at {path}",
            hint="run 'mlncla experiment constants|formulas|marginals --out DIR' first",
        ) from None
    return data
