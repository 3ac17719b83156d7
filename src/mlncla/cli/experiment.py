"""``mlncla experiment constants|formulas|marginals|rules|plot``: the paper's experiments; and
``batch-sizes|noise|scale|missing``, the studies beyond it."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from mlncla.cli.commands import HELP
from mlncla.cli.extras import require

require("matplotlib", extra="plot", command="mlncla experiment")

from mlncla.cli.experiment_tables import (  # noqa: E402
    marginals_table,
    paired_table,
    study_paired_tables,
)
from mlncla.experiments import (  # noqa: E402
    EXPERIMENTS,
    STUDIES,
    STUDY_PRESETS,
    run_experiment,
    run_study,
)
from mlncla.experiments.common import METRICS  # noqa: E402
from mlncla.experiments.formulas import STEP_DATA  # noqa: E402
from mlncla.experiments.plots import plot_results  # noqa: E402
from mlncla.experiments.results import load_results  # noqa: E402
from mlncla.knowledge import COUNT_MODES, PRIOR_MEANS, STRATEGIES, TRAINING_MODES  # noqa: E402

__all__ = ["register", "table"]


def register(commands: Any) -> None:
    """Add ``mlncla experiment`` (a subcommand per experiment and per study, and ``plot``) to
    ``commands`` (argparse's sub-parsers), each subcommand's handler as its ``run`` default."""
    parser = commands.add_parser(
        "experiment",
        help=HELP["experiment"],
        description="Reproduce the experiments of MLN-CLA (Potter, Burghouts & Sijs) on the "
        "bundled reconstruction of the Zhu et al. (2014) affordance KB: results as JSON and "
        "CSV with the config, seed, version and timings, and the figures as PNG and SVG.",
    )
    sub = parser.add_subparsers(dest="experiment", metavar="EXPERIMENT", required=True)
    for name in EXPERIMENTS:
        run = sub.add_parser(name, help=f"the {name} experiment")
        run.add_argument(
            "--preset",
            choices=("paper", "quick", "smoke"),
            default="quick",
            help="paper: the paper's runs; quick (default): fewer; smoke: a few seconds",
        )
        run.add_argument("--runs", type=int, default=None, help="override the preset's runs")
        run.add_argument("--seed", type=int, default=0, help="the first run's seed (default 0)")
        run.add_argument(
            "--count-mode",
            choices=COUNT_MODES,
            default="predicate",
            help="evidence counts z: the paper's (atoms of the formula's predicates) or only "
            "atoms matching a literal of the formula",
        )
        run.add_argument(
            "--prior-mean",
            choices=PRIOR_MEANS,
            default="stored",
            help="centre each step's training prior on the stored weights (as Alchemy) or on 0",
        )
        run.add_argument(
            "--zero-prior-comparison",
            action="store_true",
            help="also run the paper's strategies with the prior centred on 0 (rows *-mean0)",
        )
        run.add_argument(
            "--unit-clauses",
            action=argparse.BooleanOptionalAction,
            default=False,
            help="train a unit clause per query predicate in each category (default: off; "
            "see docs/results.md)",
        )
        run.add_argument(
            "--metric",
            choices=METRICS,
            default="pooled",
            help="pooled ROC AUC over all test pairs (the paper's) or the mean per-affordance AUC",
        )
        run.add_argument(
            "--affordances",
            type=int,
            choices=(15, 14),
            default=15,
            help="the label source's 15 affordances (default), or the paper's 14 (no LookThrough)",
        )
        run.add_argument(
            "--strategies",
            type=_strategies,
            default=None,
            metavar="NAME[,NAME]",
            help="cumulative learners to run, the first one the reference of the paired "
            "differences (default: naive, conservative, balanced, bayes, and for constants and "
            "marginals laplace, online; 'all': every built-in strategy: "
            f"{', '.join(_every_strategy())})",
        )
        run.add_argument(
            "--training",
            type=_modes,
            default=("default",),
            metavar="MODE[,MODE]",
            help="training modes each strategy runs in: default (its own), category (each "
            "touched category alone, the paper's), joint (together), online (AdaGrad steps)",
        )
        if name == "formulas":
            run.add_argument(
                "--step-data",
                choices=STEP_DATA,
                default="known",
                help="what each step's database holds: every predicate known so far (the "
                "paper's description) or the new formula's predicates only",
            )
        run.add_argument("--jobs", type=int, default=1, help="parallel processes (joblib)")
        run.add_argument(
            "--scheduler", default=None, metavar="ADDRESS", help="run on a Dask cluster"
        )
        run.add_argument(
            "--out",
            type=Path,
            default=Path("results") / name,
            metavar="DIR",
            help="where results and figures go (default %(default)s)",
        )
        run.set_defaults(run=_run, name=name)
    for name in STUDIES:
        study = sub.add_parser(name, help=f"the {name} study (docs/results.md)")
        study.add_argument(
            "--preset",
            choices=tuple(STUDY_PRESETS[name]),
            default="quick",
            help="how many runs and settings (default quick)",
        )
        study.add_argument("--runs", type=int, default=None, help="override the preset's runs")
        study.add_argument("--seed", type=int, default=0, help="the first run's seed (default 0)")
        study.add_argument(
            "--strategies",
            type=_strategies,
            default=None,
            metavar="NAME[,NAME]",
            help="cumulative learners to run (default: the preset's; 'all': every built-in "
            "strategy)",
        )
        study.add_argument(
            "--training",
            type=_modes,
            default=None,
            metavar="MODE[,MODE]",
            help="training modes each strategy runs in (default: the preset's)",
        )
        study.add_argument(
            "--metric",
            choices=METRICS,
            default="pooled",
            help="pooled ROC AUC over all test pairs (the paper's) or the mean per-affordance AUC",
        )
        study.add_argument("--jobs", type=int, default=1, help="parallel processes (joblib)")
        study.add_argument(
            "--scheduler", default=None, metavar="ADDRESS", help="run on a Dask cluster"
        )
        study.add_argument(
            "--out",
            type=Path,
            default=Path("results") / name,
            metavar="DIR",
            help="where results and figures go (default %(default)s)",
        )
        study.set_defaults(run=_study, name=name)
    plot = sub.add_parser("plot", help="redraw the figures of saved results")
    plot.add_argument("folder", type=Path, metavar="DIR", help="a folder of saved results")
    plot.set_defaults(run=_plot)


def _names(text: str) -> tuple[str, ...]:
    names = tuple(name.strip() for name in text.split(",") if name.strip())
    if not names:
        raise argparse.ArgumentTypeError("expected one or more names separated by commas")
    return names


def _every_strategy() -> tuple[str, ...]:
    """Every built-in strategy, the paper's first (naive is the paired tables' reference)."""
    paper = ("naive", "conservative", "balanced", "bayes")
    return (*paper, *(name for name in STRATEGIES.names() if name not in paper))


def _strategies(text: str) -> tuple[str, ...]:
    return _every_strategy() if text.strip() == "all" else _names(text)


def _modes(text: str) -> tuple[str, ...]:
    modes = _names(text)
    valid = ("default", *TRAINING_MODES)
    for mode in modes:
        if mode not in valid:
            raise argparse.ArgumentTypeError(
                f"unknown training mode {mode!r} (valid: {', '.join(valid)})"
            )
    return modes


def table(results: dict[str, Any]) -> str:
    """Mean AUC per step (rows) and learner (columns), as fixed-width text."""
    summary = results["summary"]
    learners = list(dict.fromkeys(r["learner"] for r in summary))
    steps = sorted({r["step"] for r in summary})
    cell = {(r["learner"], r["step"]): r for r in summary}
    shown = [
        name.replace("discriminative", "disc")
        .replace("generative", "gen")
        .replace("-seen", "*")
        .replace("conservative", "cons")
        for name in learners
    ]
    width = max(8, *(len(name) for name in shown))
    head = "step  " + "".join(f"{name:>{width + 2}}" for name in shown)
    lines = [head]
    for step in steps:
        values = []
        for name in learners:
            row = cell.get((name, step))
            values.append(f"{row['mean']:.4f}" if row and row["mean"] == row["mean"] else "-")
        lines.append(f"{step:>4}  " + "".join(f"{v:>{width + 2}}" for v in values))
    if any(name.endswith("-seen") for name in learners):
        lines.append("* batch learning retrained on the objects seen so far")
    if "baselines" in results:
        for method, value in results["baselines"].items():
            lines.append(f"batch {method} on all {results['objects']} objects: {value['auc']:.4f}")
    return "\n".join(lines)


def _run(args: argparse.Namespace) -> int:
    results = run_experiment(
        args.name,
        preset=args.preset,
        runs=args.runs,
        seed=args.seed,
        count_mode=args.count_mode,
        prior_mean=args.prior_mean,
        unit_clauses=args.unit_clauses,
        zero_prior=args.zero_prior_comparison,
        metric=args.metric,
        affordances=args.affordances,
        strategies=args.strategies,
        training=args.training,
        step_data=getattr(args, "step_data", None),
        jobs=args.jobs,
        scheduler=args.scheduler,
        out=args.out,
    )
    runs = results["config"]["runs"]
    print(f"{args.name} experiment, preset {args.preset}: {runs} runs, {results['dataset']}")
    print("mean test ROC AUC (95% intervals in summary.csv):")
    print(table(results))
    for extra in (paired_table(results), marginals_table(results)):
        if extra:
            print(extra)
    print(f"wall time {results['timings']['total_s']:.1f} s with --jobs {args.jobs}")
    for path in results["files"]:
        print(f"wrote {path}", file=sys.stderr)
    return 0


STUDY_KEYS = {
    "batch-sizes": ("batch", "checkpoint"),
    "noise": ("predicate", "setting", "noise"),
    "missing": ("assumption", "hidden"),
}


def study_table(results: dict[str, Any]) -> str:
    """Mean AUC per group (rows) and learner (columns); for ``scale`` also time and memory,
    for ``missing`` also CLL."""
    keys = STUDY_KEYS.get(results["experiment"], ("objects_seen",))
    blocks = [("mean test ROC AUC", results["summary"], ".4f")]
    if "cll_summary" in results:
        blocks.append(("mean test CLL per atom", results["cll_summary"], ".4f"))
    if "time_summary" in results:
        blocks.append(("wall time of one step (s), median", results["time_summary"], ".3f"))
        if "cpu_summary" in results:
            blocks.append(("CPU time of one step (s), median", results["cpu_summary"], ".3f"))
        blocks.append(("peak traced memory of one step (MiB)", results["memory_summary"], ".1f"))
    lines = []
    for title, summary, form in blocks:
        learners = list(dict.fromkeys(r["learner"] for r in summary))
        groups = list(dict.fromkeys(tuple(r[k] for k in keys) for r in summary))
        cell = {(r["learner"], tuple(r[k] for k in keys)): r["mean"] for r in summary}
        width = max(10, *(len(name) for name in learners))
        labels = [" ".join(str(g) for g in group) for group in groups]
        first = max(18, *(len(label) + 2 for label in labels))
        lines.append(f"{title}:")
        lines.append(f"{' '.join(keys):<{first}}" + "".join(f"{n:>{width + 2}}" for n in learners))
        for group, label in zip(groups, labels, strict=True):
            values = [cell.get((n, group), float("nan")) for n in learners]
            shown = [f"{v:{form}}" if v == v else "-" for v in values]
            lines.append(f"{label:<{first}}" + "".join(f"{v:>{width + 2}}" for v in shown))
    return "\n".join(lines)


def _study(args: argparse.Namespace) -> int:
    results = run_study(
        args.name,
        preset=args.preset,
        runs=args.runs,
        seed=args.seed,
        strategies=args.strategies,
        training=args.training,
        metric=args.metric,
        jobs=args.jobs,
        scheduler=args.scheduler,
        out=args.out,
    )
    runs = results["config"]["runs"]
    print(f"{args.name} study, preset {args.preset}: {runs} runs, {results['dataset']}")
    print(study_table(results))
    paired = study_paired_tables(results, STUDY_KEYS.get(args.name, ("objects_seen",)))
    if paired:
        print(paired)
    print(f"wall time {results['timings']['total_s']:.1f} s with --jobs {args.jobs}")
    for path in results["files"]:
        print(f"wrote {path}", file=sys.stderr)
    return 0


def _plot(args: argparse.Namespace) -> int:
    results = load_results(args.folder)
    folder = args.folder if args.folder.is_dir() else args.folder.parent
    for path in plot_results(results, folder):
        print(f"wrote {path}")
    return 0
