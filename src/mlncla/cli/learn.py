"""``mlncla learn MODEL.mln -t TRAIN.db``: learn weights, write an Alchemy-readable .mln.

Alchemy's ``learnwts`` command line also runs: ``mlncla learn -i M.mln -o OUT.mln -t
a.db,b.db [-ne P,Q] [-g|-d] [-noAddUnitClauses] [-multipleDatabases] [-priorStdDev S]``.
Unlike ``learnwts``, no unit clauses are added unless ``--add-unit-clauses`` is given.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from mlncla.cli.blas import pinned_openblas
from mlncla.cli.commands import HELP
from mlncla.cli.options import (
    add_model_arguments,
    add_option,
    check_output,
    model_path,
    path_list,
    predicate_list,
    writing,
)
from mlncla.cli.progress import progress_bar
from mlncla.learning import PRIOR_MEANS, learn_weights
from mlncla.learning.options import LearningOptions
from mlncla.syntax import format_mln, load_database, load_mln, save_mln

__all__ = ["register"]


def register(commands: Any) -> None:
    """Add ``mlncla learn`` to ``commands`` (argparse's sub-parsers), its handler as the ``run``
    default."""
    parser = commands.add_parser(
        "learn",
        help=HELP["learn"],
        description="Learn the weights of MODEL.mln from fully observed training databases: "
        "discriminatively (conditional likelihood of the query predicates, exact on small "
        "components) or generatively (weighted pseudo-likelihood). Writes the learned MLN, "
        "one weighted formula per line with '+' templates expanded, which Alchemy reads.",
    )
    add_model_arguments(parser)
    parser.add_argument(
        "-t",
        "--train",
        type=path_list,
        action="extend",
        required=True,
        metavar="TRAIN.db[,TRAIN.db]",
        help="training databases, comma-separated or repeated",
    )
    add_option(
        parser,
        "--method",
        owner=LearningOptions,
        name="method",
        help="discriminative (default: the conditional likelihood of the query predicates) "
        "or generative (the pseudo-likelihood of all)",
    )
    for flag, method in (("-d", "discriminative"), ("-g", "generative")):
        parser.add_argument(
            flag,
            dest="method",
            action="store_const",
            const=method,
            help=f"--method {method} (Alchemy's {flag})",
        )
    parser.add_argument(
        "-q",
        "-ne",
        "--query",
        type=predicate_list,
        action="extend",
        default=[],
        metavar="PRED[,PRED]",
        help="the predicates to predict (Alchemy's non-evidence predicates, -ne)",
    )
    add_option(
        parser,
        "--optimizer",
        owner=LearningOptions,
        name="optimizer",
        help="default: scaled conjugate gradient (discriminative, as Alchemy), L-BFGS-B "
        "(generative)",
    )
    add_option(
        parser,
        "--prior-stdev",
        "-priorStdDev",
        owner=LearningOptions,
        name="prior_stdev",
        type=float,
        metavar="S",
        help="Gaussian prior stdev (default 2 discriminative, 100 generative)",
    )
    add_option(
        parser,
        "--prior-mean",
        owner=LearningOptions,
        name="prior_mean",
        choices=PRIOR_MEANS,
        help="centre each formula's prior on its weight in MODEL.mln (default, as Alchemy's "
        "learnwts; 0 for formulas written without a weight) or on zero",
    )
    add_option(
        parser,
        "--max-iterations",
        owner=LearningOptions,
        name="max_iterations",
        type=int,
        metavar="N",
        help="optimizer iterations at most (default %(default)s)",
    )
    parser.add_argument(
        "--add-unit-clauses",
        action="store_true",
        default=None,
        help="add a unit clause per predicate (Alchemy's learnwts default)",
    )
    parser.add_argument(
        "-noAddUnitClauses",
        dest="add_unit_clauses",
        action="store_false",
        help="add no unit clause (mlncla's default)",
    )
    add_option(
        parser,
        "--multiple-databases",
        "-multipleDatabases",
        owner=LearningOptions,
        name="separate_databases",
        action="store_true",
        help="each -t file is its own world (no shared constants)",
    )
    add_option(
        parser,
        "--max-ground-atoms",
        owner=LearningOptions,
        name="max_ground_atoms",
        type=int,
        metavar="N",
        help="refuse a training world of more than N ground atoms (default %(default)s), "
        "checked before it is allocated",
    )
    add_option(
        parser,
        "--max-ground-literals",
        owner=LearningOptions,
        name="max_ground_literals",
        type=int,
        metavar="N",
        help="generative: refuse when the groundings one flip can change would hold more "
        "than N literals (default %(default)s)",
    )
    add_option(
        parser,
        "--blas-threads",
        owner=LearningOptions,
        name="blas_threads",
        type=int,
        metavar="N",
        help="threads BLAS may use while learning (default 1: the matrices are small and more "
        "threads only spin; 0: as BLAS is configured, e.g. by OPENBLAS_NUM_THREADS)",
    )
    parser.add_argument(
        "-o",
        "--output",
        type=Path,
        default=None,
        metavar="LEARNED.mln",
        help="write the learned MLN here (default: stdout)",
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    if args.output is not None:
        check_output(args.output)
    mln = load_mln(model_path(args.model, args.input))
    if args.input and args.add_unit_clauses is None:
        print(
            "note: unlike Alchemy's learnwts, no unit clauses are added; pass "
            "--add-unit-clauses for Alchemy's default, -noAddUnitClauses to keep this one",
            file=sys.stderr,
        )
    databases = [load_database(path) for path in args.train]
    with progress_bar("learning") as bar:
        result = learn_weights(
            mln,
            databases,
            method=args.method,
            query=args.query,
            optimizer=args.optimizer,
            prior_stdev=args.prior_stdev,
            prior_mean=args.prior_mean,
            max_iterations=args.max_iterations,
            add_units=bool(args.add_unit_clauses),
            separate_databases=args.multiple_databases,
            # (None when the process's OpenBLAS started with one thread: cli/blas.py)
            blas_threads=None
            if args.blas_threads == 1 and pinned_openblas()
            else args.blas_threads or None,
            max_ground_atoms=args.max_ground_atoms,
            max_ground_literals=args.max_ground_literals,
            progress=lambda i, _value: bar(i, args.max_iterations),
        )
    if args.output is not None:
        with writing(args.output):
            save_mln(result.mln, args.output)  # also warms the parsed-model cache
    else:
        sys.stdout.write(format_mln(result.mln, expand=True))
    status = "converged" if result.converged else "NOT converged (raise --max-iterations)"
    print(
        f"{result.method} learning with {result.optimizer}: {len(result.mln):,} weights, "
        f"{result.iterations} iterations, {status}, objective {result.trace[-1]:.6g}, "
        f"max |gradient| {result.gradient_norm:.2g}, {result.wall_time:.3f} s",
        file=sys.stderr,
    )
    return 0
