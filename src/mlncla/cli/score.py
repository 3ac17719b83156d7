"""``mlncla score RESULT TRUTH.db``: ROC AUC, PR AUC and CLL, per predicate and pooled."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mlncla.cli.commands import HELP
from mlncla.errors import SemanticError
from mlncla.metrics import CLL_FLOOR, average_precision, conditional_log_likelihood, roc_auc
from mlncla.syntax.db_parser import load_database
from mlncla.syntax.result_file import LabelledResult, label_result, load_result

__all__ = ["register", "scores"]

_METRICS: dict[str, Callable[[NDArray[np.bool_], NDArray[np.float64]], float]] = {
    "roc_auc": roc_auc,
    "pr_auc": average_precision,
    "cll": conditional_log_likelihood,
}


def register(commands: Any) -> None:
    """Add ``mlncla score`` to ``commands`` (argparse's sub-parsers), its handler as the ``run``
    default."""
    parser = commands.add_parser(
        "score",
        help=HELP["score"],
        description="Score an inference result (Alchemy's or mlncla's .result, or "
        "'mlncla infer --format json' output) against a truth database: ROC AUC, PR AUC "
        "(average precision) and conditional log-likelihood (mean log-probability of the "
        f"true value, probabilities clipped to [{CLL_FLOOR:.5g}, 1 - {CLL_FLOOR:.5g}] as "
        "Alchemy's smoothing does), per predicate and over all atoms. Atoms of TRUTH.db "
        "are true or false as written; atoms of the result's predicates that TRUTH.db does "
        "not list are false (closed world, as Alchemy's evaluation); atoms it marks "
        "unknown ('?') are left out.",
    )
    parser.add_argument(
        "result", type=Path, metavar="RESULT", help="an Alchemy .result file of marginals"
    )
    parser.add_argument("truth", type=Path, metavar="TRUTH.db", help="the true atoms (a .db file)")
    parser.add_argument(
        "--format", choices=("text", "json"), default="text", help="text (default) or json"
    )
    parser.set_defaults(run=run)


def scores(labelled: LabelledResult) -> dict[str, Any]:
    """Per-predicate and pooled scores; a score a group cannot have (AUC without
    positives or negatives) is None."""
    groups = np.array(labelled.predicates, dtype=object)
    per_predicate = {
        name: _group(labelled.truth[groups == name], labelled.probabilities[groups == name])
        for name in dict.fromkeys(labelled.predicates)
    }
    return {
        "predicates": per_predicate,
        "pooled": _group(labelled.truth, labelled.probabilities),
        "unknown_in_truth": labelled.unknown,
        "predicates_not_in_truth": list(labelled.not_in_truth),
    }


def _group(truth: NDArray[np.bool_], probabilities: NDArray[np.float64]) -> dict[str, Any]:
    row: dict[str, Any] = {"atoms": len(truth), "true": int(truth.sum())}
    for name, metric in _METRICS.items():
        try:
            row[name] = metric(truth, probabilities)
        except ValueError:
            row[name] = None
    return row


def run(args: argparse.Namespace) -> int:
    result = load_result(args.result)
    labelled = label_result(result, load_database(args.truth))
    if len(labelled.truth) == 0:
        raise SemanticError(
            f"{args.result}: no atom to score",
            hint="the result is empty, or TRUTH.db marks all of its atoms unknown",
        )
    table = scores(labelled)
    if args.format == "json":
        payload = {"result": str(args.result), "truth": str(args.truth), "kind": result.kind}
        sys.stdout.write(json.dumps(payload | table, indent=2) + "\n")
    else:
        sys.stdout.write(_text(table))
    for name in labelled.not_in_truth:
        print(
            f"note: {args.truth} lists no atom of '{name}'; all its atoms count as false",
            file=sys.stderr,
        )
    return 0


def _text(table: dict[str, Any]) -> str:
    rows = [*table["predicates"].items(), ("all", table["pooled"])]
    width = max(9, *(len(name) for name, _ in rows))
    lines = [
        f"{'predicate':<{width}} {'atoms':>7} {'true':>7} {'ROC AUC':>9} {'PR AUC':>9} {'CLL':>10}"
    ]
    for name, row in rows:
        values = " ".join(
            _number(row[k], w) for k, w in (("roc_auc", 9), ("pr_auc", 9), ("cll", 10))
        )
        lines.append(f"{name:<{width}} {row['atoms']:>7,} {row['true']:>7,} {values}")
    if table["unknown_in_truth"]:
        lines.append(
            f"({table['unknown_in_truth']:,} atoms unknown in the truth database, left out)"
        )
    return "\n".join(lines) + "\n"


def _number(value: float | None, width: int) -> str:
    if value is None or math.isnan(value):
        return f"{'-':>{width}}"
    return f"{value:>{width}.6f}"
