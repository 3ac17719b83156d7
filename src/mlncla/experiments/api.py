"""Running an experiment end to end: presets, parallel runs, summaries, files, figures."""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mlncla.experiments.common import dataset, run_header, summarise
from mlncla.experiments.constants import ConstantsConfig, batch_baselines, constants_run
from mlncla.experiments.formulas import FormulasConfig, formulas_run
from mlncla.experiments.paired import paired_differences
from mlncla.experiments.plots import plot_results
from mlncla.experiments.results import write_results
from mlncla.experiments.rules import RulesConfig, rules_run
from mlncla.experiments.runner import run_all
from mlncla.experiments.trajectories import marginal_changes
from mlncla.options import OptionError

__all__ = ["EXPERIMENTS", "PRESETS", "run_experiment"]

EXPERIMENTS = ("constants", "formulas", "marginals", "rules")
PAPER_STRATEGIES = ("naive", "conservative", "balanced")
PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "constants": {
        "paper": {"runs": 300, "seen_baseline_runs": 20},
        "quick": {"runs": 20, "seen_baseline_runs": 5},
        "smoke": {"runs": 2, "seen_baseline_runs": 1},
    },
    "marginals": {
        "paper": {"runs": 300, "seen_baseline_runs": 0},
        "quick": {"runs": 20, "seen_baseline_runs": 0},
        "smoke": {"runs": 2, "seen_baseline_runs": 0},
    },
    "formulas": {
        "paper": {"runs": 5},
        "quick": {"runs": 5},
        "smoke": {"runs": 1},
    },
    "rules": {
        "paper": {"runs": 20, "batch_structure_runs": 5},
        "quick": {"runs": 3, "batch_structure_runs": 1},
        "smoke": {"runs": 1, "batch_structure_runs": 0, "templates": False},
    },
}


def run_experiment(
    name: str,
    *,
    preset: str = "quick",
    runs: int | None = None,
    seed: int = 0,
    count_mode: str = "predicate",
    prior_mean: str = "stored",
    unit_clauses: bool = False,
    zero_prior: bool = False,
    metric: str = "pooled",
    affordances: int = 15,
    strategies: Sequence[str] | None = None,
    training: Sequence[str] = ("default",),
    step_data: str | None = None,
    jobs: int = 1,
    scheduler: object | None = None,
    out: Path | None = None,
    plot: bool = True,
    progress: bool | None = None,
) -> dict[str, Any]:
    """Run one of the paper's experiments; returns (and, with ``out``, writes) the results.

    ``prior_mean`` and ``unit_clauses`` configure the cumulative learners (see
    :class:`~mlncla.knowledge.LearnerConfig`); ``zero_prior`` also runs the paper's three
    strategies with the prior centred on 0, as rows ``CL-<strategy>-mean0``; ``metric`` is
    ``pooled`` (one ROC AUC over all test pairs, the paper's) or ``mauc`` (the mean of the
    per-affordance AUCs); ``affordances`` 15 (the label source) or 14 (Zhu et al.);
    ``strategies`` the cumulative learners (default: all built-in), each run in every
    mode of ``training`` (``default``: its own; ``category``, ``joint``, ``online``);
    ``step_data`` (formulas only) what each step's database holds: ``known`` (default:
    every predicate known so far) or ``new`` (the new formula's predicates only).

    The results hold, besides the per-step summary, ``paired``: every learner's AUC minus
    the first learner's, per step, over the runs (orders) they share; with marginals, how
    they move (see :func:`~mlncla.experiments.trajectories.marginal_changes`).

    Raises
    ------
    ValueError
        Unknown experiment or preset, or ``step_data`` for another experiment than formulas.
    """
    if name not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {name!r} (valid: {', '.join(EXPERIMENTS)})")
    if preset not in PRESETS[name]:
        raise ValueError(f"unknown preset {preset!r} (valid: {', '.join(PRESETS[name])})")
    options = dict(
        PRESETS[name][preset],
        seed=seed,
        count_mode=count_mode,
        prior_mean=prior_mean,
        unit_clauses=unit_clauses,
        zero_prior_strategies=PAPER_STRATEGIES if zero_prior else (),
        metric=metric,
        affordances=affordances,
        training=tuple(training),
    )
    if step_data is not None:
        if name != "formulas":
            raise ValueError(f"step_data is an option of the formulas experiment, not {name!r}")
        options["step_data"] = step_data
    if strategies is not None:
        options["strategies"] = tuple(strategies)
    if runs is not None:
        options["runs"] = runs
    started = time.perf_counter()
    config: ConstantsConfig | FormulasConfig | RulesConfig
    function: Any
    if name == "rules":
        if tuple(training) != ("default",) or zero_prior:
            raise OptionError(
                "the rules experiment sets its learners' training itself (osl, and the "
                "templates' own): training and zero_prior are options of the others",
                hint="leave out --training and --zero-prior-comparison",
            )
        options.pop("zero_prior_strategies")
        options.pop("training")
        config, function = RulesConfig(**options), rules_run
    elif name == "formulas":
        config, function = FormulasConfig(**options), formulas_run
    else:
        config, function = ConstantsConfig(**options), constants_run
    outputs = run_all(
        function,
        config,
        range(config.runs),
        jobs=jobs,
        scheduler=scheduler,
        progress=progress,
        description=name,
    )
    runs_time = time.perf_counter() - started
    rows = [row for output in outputs for row in output["rows"]]
    pairs = [row for output in outputs for row in output["pairs"]]
    data = dataset(config.affordances)
    keys = ["step", "objects_seen"] if name != "formulas" else ["step"]
    results: dict[str, Any] = {
        **run_header(name, preset, config, seed, jobs, scheduler, outputs, rows),
        "summary": summarise(rows, ["learner", *keys], "auc"),
        "paired": paired_differences(rows, keys, "auc"),
        "pairs": pairs,
        "pair_summary": summarise(pairs, ["learner", "step", "pair"], "probability")
        if pairs
        else [],
        "true_pairs": sorted(
            f"{o}-{a}"
            for o, a in getattr(config, "pairs", ())
            if f"{data.query}({o},{a})" in data.true_atoms()
        ),
    }
    if pairs:
        results.update(marginal_changes(pairs))
    if name == "rules":
        results["clause_summary"] = summarise(rows, ["learner", *keys], "clauses")
    elif name != "formulas":
        results["baselines"] = batch_baselines(config.affordances, config.metric)
    results["timings"] = {
        "runs_s": runs_time,
        "total_s": time.perf_counter() - started,
        "mean_learn_step_s": summarise(rows, ["learner"], "learn_time"),
    }
    if out is not None:
        written = write_results(out, results)
        if plot:
            written += plot_results(results, out)
        results["files"] = [str(p) for p in written]
    return results
