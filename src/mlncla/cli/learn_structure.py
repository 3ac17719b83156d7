"""``mlncla learn-structure MODEL.mln -t TRAIN.db``: add clauses by beam search (Kok &
Domingos 2005, Alchemy's ``learnstruct``) and write the learned, Alchemy-readable .mln."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from mlncla.cli.commands import HELP
from mlncla.cli.options import add_option, check_output, option_default, predicate_list, writing
from mlncla.cli.progress import progress_bar
from mlncla.structure import StructureOptions, StructureResult, learn_structure
from mlncla.syntax import format_mln, load_database, load_mln, save_mln

__all__ = ["register"]


def register(commands: Any) -> None:
    """Add ``mlncla learn-structure`` to ``commands`` (argparse's sub-parsers), its handler as the
    ``run`` default."""
    parser = commands.add_parser(
        "learn-structure",
        help=HELP["learn-structure"],
        description="Add clauses to MODEL.mln (or to its unit clauses, if it has no "
        "formulas) by Kok & Domingos' beam search, as Alchemy's learnstruct: candidates "
        "grow, shrink or flip one literal at a time and are scored by the weighted "
        "pseudo-log-likelihood minus a penalty per literal. Writes the learned MLN, one "
        "weighted formula per line with '+' templates expanded, which Alchemy reads. "
        "--discriminative -q P scores '+' templates by the held-out conditional "
        "log-likelihood of P given the evidence instead.",
    )
    parser.add_argument("model", type=Path, metavar="MODEL.mln", help="the initial model")
    parser.add_argument(
        "-t",
        "--train",
        type=Path,
        action="append",
        required=True,
        metavar="TRAIN.db",
        help="a training database (repeatable)",
    )
    parser.add_argument(
        "-o",
        "--output",
        type=Path,
        default=None,
        metavar="OUT.mln",
        help="write the learned MLN here (default: stdout)",
    )
    for flags, name, kind, metavar, text in (
        (("--beam-size",), "beam_size", int, "N", "clauses kept per search step"),
        (("--penalty",), "penalty", float, "P", "score penalty per literal"),
        (("--max-vars",), "max_variables", int, "N", "variables per clause at most"),
        (("--max-literals",), "max_literals", int, "N", "literals per clause at most"),
        (("--min-weight",), "min_weight", float, "W", "drop clauses with a smaller |weight|"),
        (("--folds",), "folds", int, "K", "held-out folds (--discriminative)"),
        (("--seed",), "seed", int, "N", "shuffles the folds"),
    ):
        add_option(
            parser,
            *flags,
            owner=StructureOptions,
            name=name,
            type=kind,
            metavar=metavar,
            help=f"{text} (default %(default)s)",
        )
    add_option(
        parser,
        "--max-clauses",
        owner=StructureOptions,
        name="max_clauses",
        type=int,
        metavar="N",
        help="stop after N clauses (default: when no clause improves the score)",
    )
    parser.add_argument(
        "--predicates",
        type=predicate_list,
        default=None,
        metavar="PRED[,PRED]",
        help="build clauses from these predicates only (default: all)",
    )
    parser.add_argument(
        "-q",
        "--query",
        type=predicate_list,
        default=None,
        metavar="PRED[,PRED]",
        help="score the pseudo-likelihood of these predicates only (Alchemy's -ne); "
        "with --discriminative, the predicates to predict",
    )
    parser.add_argument(
        "--no-constants",
        dest="constants",
        action="store_false",
        default=option_default(StructureOptions, "constants"),
        help="never put constants of declared domains into clauses",
    )
    parser.add_argument(
        "--multiple-databases",
        action="store_true",
        help="each -t file is its own world (no shared constants)",
    )
    add_option(
        parser,
        "--discriminative",
        owner=StructureOptions,
        name="discriminative",
        action="store_true",
        help="score clauses by the held-out conditional log-likelihood of the -q predicates "
        "given the evidence, with '+' template candidates (one query literal each)",
    )
    add_option(
        parser,
        "--max-scored",
        owner=StructureOptions,
        name="max_scored",
        type=int,
        metavar="N",
        help="stop searching once N candidates are scored (default: no limit)",
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    if args.output is not None:
        check_output(args.output)
    mln = load_mln(args.model)
    databases = [load_database(path) for path in args.train]
    with progress_bar("structure search", unit=" clauses") as bar:
        result = learn_structure(
            mln,
            databases,
            predicates=args.predicates,
            query=args.query,
            beam_size=args.beam_size,
            penalty=args.penalty,
            max_variables=args.max_vars,
            max_literals=args.max_literals,
            min_weight=args.min_weight,
            max_clauses=args.max_clauses,
            constants=args.constants,
            separate_databases=args.multiple_databases,
            discriminative=args.discriminative,
            folds=args.folds,
            seed=args.seed,
            max_scored=args.max_scored,
            progress=lambda clauses, score: bar(clauses, args.max_clauses, f"score {score:.5g}"),
        )
    if args.output is not None:
        with writing(args.output):
            save_mln(result.mln, args.output)  # also warms the parsed-model cache
    else:
        sys.stdout.write(format_mln(result.mln, expand=True))
    sys.stderr.write(summary(result))
    return 0


def summary(result: StructureResult) -> str:
    """What the search did and the clauses it kept, best first, as text."""
    added = len(result.clauses)
    if result.options.discriminative:
        head = (
            f"discriminative structure search: {added} template{'s' if added != 1 else ''} "
            f"added in {result.iterations} rounds ({result.candidates:,} candidates screened, "
            f"{result.evaluations:,} scored held out, {result.groundings:,} clause families "
            f"grounded), held-out CLL {result.initial_score:.6g} -> {result.score:.6g}"
        )
    else:
        head = (
            f"structure search: {added} clause{'s' if added != 1 else ''} added in "
            f"{result.iterations} beam searches ({result.candidates:,} candidates screened, "
            f"{result.evaluations:,} re-scored, {result.groundings:,} clause families "
            f"grounded), score {result.initial_score:.6g} -> {result.score:.6g}"
        )
    lines = [f"{head}, {result.wall_time:.2f} s"]
    if result.clauses:
        width = max(len("weight"), *(len(f"{c.weight:.3f}") for c in result.clauses))
        lines.append(f"  {'gain':>8}  {'weight':>{width}}  clause")
        for clause in sorted(result.clauses, key=lambda c: -c.gain):
            many = (
                f"  ({clause.formulas} formulas, largest |weight|)" if clause.formulas > 1 else ""
            )
            lines.append(
                f"  {clause.gain:8.4f}  {clause.weight:{width}.3f}  {clause.formula}{many}"
            )
    if result.pruned:
        lines.append(f"pruned {len(result.pruned)}: {'; '.join(result.pruned)}")
    return "\n".join(lines) + "\n"
