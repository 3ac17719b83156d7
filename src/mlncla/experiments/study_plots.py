"""Figures of the studies (batch sizes, noise, scale, missing observations), drawn from
cached results only."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from mlncla.experiments.plots import NOTE, _colour, _other_mode, _save

__all__ = ["plot_study"]


def _style(learner: str) -> str:
    if learner.startswith("batch"):
        return "--"
    return "-.s" if _other_mode(learner) else "-o"


def plot_batch_sizes(results: dict[str, Any], folder: Path) -> list[Path]:
    summary = results["summary"]
    batches = list(dict.fromkeys(r["batch"] for r in summary))
    learners = list(dict.fromkeys(r["learner"] for r in summary))
    figure = Figure(figsize=(4 * len(batches) + 2.5, 4.2))
    grid = figure.subplots(1, len(batches), sharey=True, squeeze=False)[0]
    for axes, batch in zip(grid, batches, strict=True):
        for learner in learners:
            rows = sorted(
                (r for r in summary if r["batch"] == batch and r["learner"] == learner),
                key=lambda r: r["checkpoint"],
            )
            x = [r["checkpoint"] for r in rows]
            axes.plot(
                x,
                [r["mean"] for r in rows],
                _style(learner),
                ms=3,
                label=learner,
                color=_colour(learner),
            )
            axes.fill_between(
                x,
                [r["low"] for r in rows],
                [r["high"] for r in rows],
                color=_colour(learner),
                alpha=0.12,
                lw=0,
            )
        title = "random sizes per step" if batch == "random" else f"steps of {batch}"
        axes.set_title(title, fontsize=10)
        axes.set_xlabel("training objects seen")
        axes.grid(alpha=0.3)
    grid[0].set_ylabel("test ROC AUC")
    grid[-1].legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    figure.suptitle(
        f"Step size: mean and 95% interval over {results['config']['runs']} runs", fontsize=11
    )
    figure.text(0.01, -0.02, NOTE, fontsize=7, color="#555555")
    return _save(figure, folder, "batch_sizes")


NOISE_NAMES = {
    "HasVisualAttribute": "visual attributes",
    "IsA": "categories",
    "HasAffordance": "affordances",
}


def plot_noise(results: dict[str, Any], folder: Path) -> list[Path]:
    summary = results["summary"]

    def panel(row: dict[str, Any]) -> tuple[str, str]:
        # results from before the study flipped other predicates have no "predicate"
        return row.get("predicate", "HasVisualAttribute"), row["setting"]

    panels = list(dict.fromkeys(panel(r) for r in summary))
    learners = list(dict.fromkeys(r["learner"] for r in summary))
    figure = Figure(figsize=(4.5 * len(panels) + 2.5, 4.2))
    grid = figure.subplots(1, len(panels), sharey=True, squeeze=False)[0]
    for axes, (predicate, setting) in zip(grid, panels, strict=True):
        mine = [r for r in summary if panel(r) == (predicate, setting)]
        for learner in learners:
            rows = sorted(
                (r for r in mine if r["learner"] == learner),
                key=lambda r: r["noise"],
            )
            x = [r["noise"] for r in rows]
            mean = [r["mean"] for r in rows]
            errors = [
                [m - r["low"] for m, r in zip(mean, rows, strict=True)],
                [r["high"] - m for m, r in zip(mean, rows, strict=True)],
            ]
            axes.errorbar(
                x,
                mean,
                yerr=errors,
                fmt=_style(learner),
                ms=3,
                capsize=2,
                label=learner,
                color=_colour(learner),
            )
        where = "test evidence" if setting == "test" else "training and test evidence"
        if predicate == "HasAffordance":
            where = "training data"
        name = NOISE_NAMES.get(predicate, predicate)
        axes.set_title(f"{name} flipped in the {where}", fontsize=10)
        axes.set_xlabel("fraction p of atoms flipped")
        axes.grid(alpha=0.3)
    grid[0].set_ylabel("test ROC AUC after 40 objects")
    grid[-1].legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    figure.suptitle(
        f"Noise: mean and 95% interval over {results['config']['runs']} runs", fontsize=11
    )
    figure.text(0.01, -0.02, NOTE, fontsize=7, color="#555555")
    return _save(figure, folder, "noise")


def plot_scale(results: dict[str, Any], folder: Path) -> list[Path]:
    # CPU time where measured: on a shared machine the wall time counts the others too
    timing = "cpu_summary" if "cpu_summary" in results else "time_summary"
    panels = (
        (timing, f"{'CPU' if timing == 'cpu_summary' else 'wall'} time of one step (s)", True),
        ("memory_summary", "peak traced memory of one step (MiB)", True),
        ("summary", "test ROC AUC", False),
    )
    figure = Figure(figsize=(15, 4.2))
    grid = figure.subplots(1, 3)
    for axes, (key, label, log) in zip(grid, panels, strict=True):
        summary = results[key]
        for learner in dict.fromkeys(r["learner"] for r in summary):
            rows = sorted(
                (r for r in summary if r["learner"] == learner), key=lambda r: r["objects_seen"]
            )
            shown = (
                "batch retraining on all seen"
                if learner.startswith("batch")
                else (f"{learner}, a step of {results['config']['step_objects']} objects (median)")
            )
            axes.plot(
                [r["objects_seen"] for r in rows],
                [r["mean"] for r in rows],
                _style(learner),
                ms=4,
                label=shown,
                color=_colour(learner),
            )
        axes.set_xscale("log")
        if log:
            axes.set_yscale("log")
        axes.set_xlabel("objects seen")
        axes.set_ylabel(label)
        axes.grid(alpha=0.3, which="both")
    grid[0].legend(fontsize=7)
    figure.suptitle(
        "Scale: a cumulative step against batch retraining (synthetic objects)", fontsize=11
    )
    figure.text(0.01, -0.02, NOTE, fontsize=7, color="#555555")
    figure.tight_layout()
    return _save(figure, folder, "scale")


ASSUMPTION_STYLES = {
    "open": ("#d62728", "-o", "open world"),
    "closed": ("#1f77b4", "-s", "closed world"),
    "functional": ("#2ca02c", "-^", "functional blocks"),
}


def plot_missing(results: dict[str, Any], folder: Path) -> list[Path]:
    """ROC AUC (top) and CLL (bottom) against the number of hidden properties: one panel
    per learner, one line per assumption."""
    panels = (("summary", "test ROC AUC"), ("cll_summary", "test CLL (mean per atom)"))
    learners = list(dict.fromkeys(r["learner"] for r in results["summary"]))
    figure = Figure(figsize=(3.6 * len(learners) + 2.5, 7.0))
    grid = figure.subplots(2, len(learners), sharex=True, sharey="row", squeeze=False)
    for row, (key, label) in enumerate(panels):
        summary = results[key]
        for column, learner in enumerate(learners):
            axes = grid[row][column]
            assumptions = list(dict.fromkeys(r["assumption"] for r in summary))
            for offset, assumption in enumerate(assumptions):
                colour, style, shown = ASSUMPTION_STYLES[assumption]
                mine = [r for r in summary if r["learner"] == learner]
                rows = sorted(
                    (r for r in mine if r["assumption"] == assumption), key=lambda r: r["hidden"]
                )
                # a small shift apart, so that equal points (k = 0) stay visible
                x = [r["hidden"] + 0.06 * (offset - 1) for r in rows]
                mean = [r["mean"] for r in rows]
                errors = [
                    [m - r["low"] for m, r in zip(mean, rows, strict=True)],
                    [r["high"] - m for m, r in zip(mean, rows, strict=True)],
                ]
                axes.errorbar(
                    x, mean, yerr=errors, fmt=style, ms=3, capsize=2, label=shown, color=colour
                )
            if row == 0:
                axes.set_title(learner, fontsize=10)
            else:
                axes.set_xlabel("property predicates hidden per test object (k)")
            axes.set_xticks(sorted({r["hidden"] for r in summary}))
            axes.grid(alpha=0.3)
        grid[row][0].set_ylabel(label)
    grid[0][-1].legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    figure.suptitle(
        f"Missing observations: mean and 95% interval over {results['config']['runs']} runs",
        fontsize=11,
    )
    figure.text(0.01, 0.0, NOTE, fontsize=7, color="#555555")
    return _save(figure, folder, "missing")


def plot_study(results: dict[str, Any], folder: Path) -> list[Path]:
    """Draw the figures of a study's saved ``results`` (``batch-sizes``, ``noise``, ``scale`` or
    ``missing``) into ``folder``, as PNG and SVG; returns the files written."""
    plots = {
        "batch-sizes": plot_batch_sizes,
        "noise": plot_noise,
        "scale": plot_scale,
        "missing": plot_missing,
    }
    return plots[results["experiment"]](results, folder)
