"""The studies beyond the paper, end to end: ``batch-sizes``, ``noise``, ``scale`` and
``missing``.

Each has presets (``smoke`` for the tests, ``quick``, ``full``), runs in parallel like the
paper's experiments, and writes ``results.json``, ``runs.csv``, ``summary.csv`` (mean and
95 % interval per group), ``paired.csv`` (every learner minus the first one, per group,
over the runs they share; likewise for the other summaries) and its figure as PNG and SVG.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mlncla.experiments.batch_sizes import BatchSizesConfig, batch_sizes_run
from mlncla.experiments.common import run_header, summarise
from mlncla.experiments.missing import MissingConfig, missing_run
from mlncla.experiments.noise import NoiseConfig, noise_run
from mlncla.experiments.paired import paired_differences
from mlncla.experiments.results import write_results
from mlncla.experiments.runner import run_all
from mlncla.experiments.scale import ScaleConfig, scale_run
from mlncla.experiments.study_plots import plot_study

__all__ = ["STUDIES", "STUDY_PRESETS", "run_study"]

STUDIES = ("batch-sizes", "noise", "scale", "missing")
ALL = ("naive", "conservative", "balanced", "bayes", "laplace", "online")
STUDY_PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "batch-sizes": {
        "full": {"runs": 20, "strategies": ALL, "training": ("default", "joint")},
        "quick": {"runs": 5, "strategies": ALL, "training": ("default", "joint")},
        "smoke": {"runs": 1, "strategies": ("naive", "laplace"), "sizes": (10, "random")},
    },
    "noise": {
        "full": {"runs": 20, "strategies": ALL, "training": ("default", "joint")},
        "quick": {"runs": 5, "strategies": ALL, "training": ("default", "joint")},
        "smoke": {
            "runs": 1,
            "strategies": ("naive", "laplace"),
            "levels": (0.0, 0.2),
            "predicates": ("HasVisualAttribute", "HasAffordance"),
            "batch_size": 20,
        },
    },
    "scale": {
        "full": {"runs": 3, "strategies": ("laplace", "naive"), "training": ("default", "joint")},
        "quick": {
            "runs": 1,
            "strategies": ("laplace", "naive"),
            "training": ("default", "joint"),
            "sizes": (40, 200, 1000, 5000),
        },
        "smoke": {"runs": 1, "sizes": (10, 20)},
    },
    "missing": {
        "full": {"runs": 50},
        "quick": {"runs": 5},
        "smoke": {
            "runs": 1,
            "strategies": ("naive",),
            "hidden": (0, 1),
            "test_objects": 3,
            "samples": 100,
            "batch_size": 20,
        },
    },
}
# the summaries of each study beside the AUC's: (summary, paired table, value)
_EXTRA: dict[str, tuple[tuple[str, str, str], ...]] = {
    "scale": (
        ("time_summary", "time_paired", "step_s"),
        ("cpu_summary", "cpu_paired", "step_cpu_s"),
        ("memory_summary", "memory_paired", "step_peak_mib"),
    ),
    "missing": (("cll_summary", "cll_paired", "cll"),),
}
_CONFIGS: dict[str, Any] = {
    "batch-sizes": (BatchSizesConfig, batch_sizes_run, ["learner", "batch", "checkpoint"]),
    "noise": (NoiseConfig, noise_run, ["learner", "predicate", "setting", "noise"]),
    "scale": (ScaleConfig, scale_run, ["learner", "objects_seen"]),
    "missing": (MissingConfig, missing_run, ["learner", "assumption", "hidden"]),
}


def run_study(
    name: str,
    *,
    preset: str = "quick",
    runs: int | None = None,
    seed: int = 0,
    strategies: Sequence[str] | None = None,
    training: Sequence[str] | None = None,
    metric: str = "pooled",
    jobs: int = 1,
    scheduler: object | None = None,
    out: Path | None = None,
    plot: bool = True,
    progress: bool | None = None,
) -> dict[str, Any]:
    """Run one study; returns (and, with ``out``, writes) the results.

    Raises
    ------
    ValueError
        Unknown study or preset, or bad options.
    """
    if name not in STUDIES:
        raise ValueError(f"unknown study {name!r} (valid: {', '.join(STUDIES)})")
    if preset not in STUDY_PRESETS[name]:
        raise ValueError(f"unknown preset {preset!r} (valid: {', '.join(STUDY_PRESETS[name])})")
    options = dict(STUDY_PRESETS[name][preset], seed=seed, metric=metric)
    for key, value in (("runs", runs), ("strategies", strategies), ("training", training)):
        if value is not None:
            options[key] = value if key == "runs" else tuple(value)  # type: ignore[arg-type]
    config_type, function, keys = _CONFIGS[name]
    config = config_type(**options)
    started = time.perf_counter()
    outputs = run_all(
        function,
        config,
        range(config.runs),
        jobs=jobs,
        scheduler=scheduler,
        progress=progress,
        description=name,
    )
    rows = [row for output in outputs for row in output["rows"]]
    results = run_header(name, preset, config, seed, jobs, scheduler, outputs, rows)
    results["summary"] = summarise(rows, keys, "auc")
    results["paired"] = paired_differences(rows, keys[1:], "auc")
    for summary, paired, value in _EXTRA.get(name, ()):
        results[summary] = summarise(rows, keys, value)
        results[paired] = paired_differences(rows, keys[1:], value)
    if name == "missing":
        results["hidden"] = [output["hidden"] for output in outputs]
        results["functional"] = list(outputs[0]["functional"])
    results["timings"] = {"total_s": time.perf_counter() - started}
    if out is not None:
        written = write_results(out, results)
        if plot:
            written += plot_study(results, out)
        results["files"] = [str(p) for p in written]
    return results
