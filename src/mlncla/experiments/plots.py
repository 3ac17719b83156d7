"""The paper's figures, drawn from cached results only (PNG and SVG)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

# Figures are built as matplotlib Figure objects, not through pyplot: no global backend is
# switched (a notebook keeps its inline figures) and no window is ever opened.
from matplotlib.figure import Figure

__all__ = ["plot_constants", "plot_formulas", "plot_marginals", "plot_results"]

COLOURS = {
    "CL-naive": "#d62728",
    "CL-conservative": "#ff7f0e",
    "CL-balanced": "#2ca02c",
    "CL-bayes": "#1f77b4",
    "CL-laplace": "#9467bd",
    "CL-laplace-full": "#e377c2",
    "CL-online": "#8c564b",
    "batch-discriminative-seen": "#7f7f7f",
    "batch-generative-seen": "#bcbd22",
    "batch-discriminative": "#7f7f7f",
    "batch-generative": "#bcbd22",
}
NOTE = "Data: reconstructed Zhu et al. (2014) affordance KB, not the original"
ZERO_PRIOR = "-mean0"  # the comparison rows: the same strategy, training prior centred on 0


MODES = ("-joint", "-category", "-online")  # a strategy run in another training mode


def _base(learner: str) -> str:
    """The strategy's own label: ``CL-naive-joint`` -> ``CL-naive`` (but ``CL-online`` is a
    strategy, not ``CL`` in the online mode)."""
    learner = learner.removesuffix(ZERO_PRIOR)
    for mode in MODES:
        if learner.endswith(mode) and learner.removesuffix(mode) in COLOURS:
            return learner.removesuffix(mode)
    return learner


def _other_mode(learner: str) -> bool:
    return _base(learner) != learner.removesuffix(ZERO_PRIOR)


def _colour(learner: str) -> str | None:
    return COLOURS.get(_base(learner))


def _label(learner: str) -> str:
    if learner.endswith(ZERO_PRIOR):
        return f"{learner.removesuffix(ZERO_PRIOR)}, prior mean 0 (comparison)"
    return learner


def _save(figure: Figure, folder: Path, name: str) -> list[Path]:
    paths = [folder / f"{name}.png", folder / f"{name}.svg"]
    for path in paths:
        figure.savefig(path, dpi=150, bbox_inches="tight")
    return paths


def plot_constants(results: dict[str, Any], folder: Path) -> list[Path]:
    """Fig. 3a: test AUC against the share of training objects seen."""
    summary = results["summary"]
    total = results["objects"]
    figure = Figure(figsize=(7.5, 4.8))
    axes = figure.subplots()
    learners = list(dict.fromkeys(row["learner"] for row in summary))
    for learner in learners:
        rows = sorted((r for r in summary if r["learner"] == learner), key=lambda r: r["step"])
        x = [100 * r["objects_seen"] / total for r in rows]
        mean = [r["mean"] for r in rows]
        dashed = learner.startswith("batch")
        label = _label(learner).replace("batch-", "batch ")
        label = label.replace("-seen", f" (objects seen so far, {rows[0]['n']} runs)")
        style = "--" if dashed else (":x" if learner.endswith(ZERO_PRIOR) else "-o")
        style = "-.s" if _other_mode(learner) else style
        axes.plot(x, mean, style, color=_colour(learner), label=label, ms=4)
        axes.fill_between(
            x,
            [r["low"] for r in rows],
            [r["high"] for r in rows],
            color=_colour(learner),
            alpha=0.15,
            lw=0,
        )
    for method, style in (("discriminative", ":"), ("generative", "-.")):
        auc = results["baselines"][method]["auc"]
        axes.axhline(
            auc,
            ls=style,
            color="black",
            lw=1.2,
            label=f"batch {method}, all {total} objects ({auc:.3f})",
        )
    axes.set_xlabel("training objects seen (%)")
    axes.set_ylabel("test ROC AUC (330 object-affordance pairs)")
    runs = results["config"]["runs"]
    axes.set_title(
        f"Learning new object constants: mean and 95% interval over {runs} runs", fontsize=10
    )
    axes.grid(alpha=0.3)
    axes.legend(fontsize=7.5, loc="center left", bbox_to_anchor=(1.01, 0.5))
    figure.text(0.01, -0.02, NOTE, fontsize=7, color="#555555")
    return _save(figure, folder, "fig3a_constants")


def plot_formulas(results: dict[str, Any], folder: Path) -> list[Path]:
    """Fig. 3b: AUC per step (one new formula per step); points, not lines."""
    summary = results["summary"]
    learners = list(dict.fromkeys(row["learner"] for row in summary))
    figure = Figure(figsize=(7.5, 4.8))
    axes = figure.subplots()
    width = 0.8 / max(len(learners), 1)
    for k, learner in enumerate(learners):
        rows = sorted((r for r in summary if r["learner"] == learner), key=lambda r: r["step"])
        x = [r["step"] - 0.4 + width * (k + 0.5) for r in rows]
        mean = [r["mean"] for r in rows]
        errors = [
            [m - r["low"] for m, r in zip(mean, rows, strict=True)],
            [r["high"] - m for m, r in zip(mean, rows, strict=True)],
        ]
        axes.errorbar(
            x,
            mean,
            yerr=errors,
            fmt="x" if learner.endswith(ZERO_PRIOR) else "o",
            color=_colour(learner),
            label=_label(learner),
            ms=5,
            capsize=2,
        )
    axes.set_xticks(range(1, 6))
    # results written before step_data existed trained on the new predicates only
    if results["config"].get("step_data", "new") == "known":
        axes.set_xlabel("learning step (one new formula each; evidence of every known predicate)")
    else:
        axes.set_xlabel("learning step (one new formula and its predicates' evidence each)")
    axes.set_ylabel("test ROC AUC (known predicates only)")
    axes.set_title(
        f"Learning new formulas: mean and 95% interval over {results['config']['runs']} "
        "formula orders (compare within a step)",
        fontsize=10,
    )
    axes.grid(alpha=0.3, axis="y")
    axes.legend(fontsize=7.5, loc="center left", bbox_to_anchor=(1.01, 0.5))
    figure.text(0.01, -0.02, NOTE, fontsize=7, color="#555555")
    return _save(figure, folder, "fig3b_formulas")


def plot_marginals(results: dict[str, Any], folder: Path) -> list[Path]:
    """Fig. 4: predicted probability of nine object-affordance pairs over the steps."""
    summary = results["pair_summary"]
    pairs = list(dict.fromkeys(r["pair"] for r in summary))
    truth = set(results.get("true_pairs", []))
    figure = Figure(figsize=(10, 8))
    grid = figure.subplots(3, 3, sharex=True, sharey=True)
    for axes, pair in zip(grid.ravel(), pairs, strict=False):
        for learner in dict.fromkeys(r["learner"] for r in summary):
            rows = sorted(
                (r for r in summary if r["pair"] == pair and r["learner"] == learner),
                key=lambda r: r["step"],
            )
            steps = [r["step"] for r in rows]
            axes.plot(
                steps,
                [r["mean"] for r in rows],
                ":x" if learner.endswith(ZERO_PRIOR) else "-o",
                ms=3,
                color=_colour(learner),
                label=_label(learner),
            )
            axes.fill_between(
                steps,
                [r["low"] for r in rows],
                [r["high"] for r in rows],
                color=_colour(learner),
                alpha=0.12,
                lw=0,
            )
        state = "true" if pair in truth else "false"
        axes.set_title(f"{pair.replace('-', ' / ')} (truth: {state})", fontsize=9)
        axes.axhline(0.5, color="black", lw=0.6, ls=":")
        axes.set_ylim(0, 1)
        axes.grid(alpha=0.3)
    for axes in grid[-1]:
        axes.set_xlabel("learning step (5 objects each)")
    for axes in grid[:, 0]:
        axes.set_ylabel("P(object has affordance)")
    grid[0, 0].legend(fontsize=7)
    figure.suptitle(
        f"Predicted marginals over the learning steps (mean, 95% interval, "
        f"{results['config']['runs']} runs)",
        fontsize=11,
    )
    figure.text(0.01, -0.01, NOTE, fontsize=7, color="#555555")
    figure.tight_layout()
    return _save(figure, folder, "fig4_marginals")


def plot_results(results: dict[str, Any], folder: Path) -> list[Path]:
    """Draw the figures of saved experiment ``results`` (as :func:`load_results` reads them) into
    ``folder``, each as PNG and SVG.

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    ValueError
        If ``results["experiment"]`` names no known experiment.
    """
    experiment = results["experiment"]
    if experiment == "constants":
        return plot_constants(results, folder) + (
            plot_marginals(results, folder) if results.get("pair_summary") else []
        )
    if experiment == "formulas":
        return plot_formulas(results, folder)
    if experiment == "marginals":
        return plot_marginals(results, folder)
    if experiment == "rules":
        from mlncla.experiments.rules import plot_rules  # it imports this module

        return plot_rules(results, folder)
    if experiment in ("batch-sizes", "noise", "scale", "missing"):
        from mlncla.experiments.study_plots import plot_study  # it imports this module

        return plot_study(results, folder)
    raise ValueError(f"unknown experiment {experiment!r}")
