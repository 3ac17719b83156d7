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

from mlncla.cli.commands import HELP
from mlncla.cli.options import (
    add_atom_limit,
    add_model_arguments,
    check_output,
    model_path,
    path_list,
    predicate_list,
    writing,
)
from mlncla.cli.progress import progress_bar
from mlncla.learning import OPTIMIZERS, PRIOR_MEANS, learn_weights
from mlncla.learning.options import METHODS as LEARNING_METHODS
from mlncla.syntax import format_mln, load_database, load_mln, save_mln

__all__ = ["register"]


def register(commands: Any) -> None:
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
    parser.add_argument("--method", choices=LEARNING_METHODS, default="discriminative")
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
    parser.add_argument("--optimizer", choices=OPTIMIZERS.names(), default=None)
    parser.add_argument(
        "--prior-stdev",
        "-priorStdDev",
        type=float,
        default=None,
        help="Gaussian prior stdev (default 2 discriminative, 100 generative)",
    )
    parser.add_argument(
        "--prior-mean",
        choices=PRIOR_MEANS,
        default="input",
        help="centre each formula's prior on its weight in MODEL.mln (default, as Alchemy's "
        "learnwts; 0 for formulas written without a weight) or on zero",
    )
    parser.add_argument("--max-iterations", type=int, default=1000)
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
    parser.add_argument(
        "--multiple-databases",
        "-multipleDatabases",
        action="store_true",
        help="each -t file is its own world (no shared constants)",
    )
    add_atom_limit(parser)
    parser.add_argument(
        "--blas-threads",
        type=int,
        default=1,
        metavar="N",
        help="threads BLAS may use while learning (default 1: the matrices are small and more "
        "threads only spin; 0: as BLAS is configured, e.g. by OPENBLAS_NUM_THREADS)",
    )
    parser.add_argument("-o", "--output", type=Path, default=None, metavar="LEARNED.mln")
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
            blas_threads=args.blas_threads or None,
            max_ground_atoms=args.max_ground_atoms,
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
