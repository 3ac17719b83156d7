"""``mlncla infer MODEL.mln -e EV.db -q Pred``: marginals or MAP, Alchemy's .result format.

Alchemy's command line also runs: ``mlncla infer -i M.mln -e a.db,b.db -r OUT -q P,Q(A,x)
[-cw P] [-ow P] [-ms|-p|-a|-m] [-seed N] [-maxSteps N]``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from mlncla.cli.commands import HELP
from mlncla.cli.options import (
    add_atom_limit,
    add_model_arguments,
    add_option,
    add_world_arguments,
    check_output,
    model_path,
    path_list,
    print_answer,
)
from mlncla.cli.progress import kernel_build_bar, progress_bar
from mlncla.errors import ConvergenceError, SemanticError
from mlncla.grounding import GroundingOptions
from mlncla.inference import explain, infer
from mlncla.inference.assumptions import check_world_options
from mlncla.inference.engine import InferenceOptions
from mlncla.syntax import load_evidence, load_mln
from mlncla.syntax.query import parse_query

__all__ = ["register"]


def register(commands: Any) -> None:
    """Add ``mlncla infer`` to ``commands`` (argparse's sub-parsers), its handler as the ``run``
    default."""
    parser = commands.add_parser(
        "infer",
        help=HELP["infer"],
        description="Ground MODEL.mln against the evidence and answer the query (--method "
        "auto): exactly on components small enough to enumerate, or to eliminate within "
        "--exact-max-table; by Gibbs sampling on others without hard or near-deterministic "
        "formulas; by MC-SAT on those with hard ones; by parallel tempering on "
        "near-deterministic couplings and where the chains disagree. Sampled "
        "components run several chains; one that has not converged (split-R-hat > 1.1) is "
        "reported as a warning (with --strict: an error, exit status 3).",
    )
    add_model_arguments(parser)
    parser.add_argument(
        "-e",
        "--evidence",
        type=path_list,
        action="extend",
        default=[],
        metavar="EV.db[,EV.db]",
        help="evidence databases, comma-separated or repeated",
    )
    parser.add_argument(
        "-q",
        "--query",
        action="append",
        required=True,
        metavar="QUERY[,QUERY]",
        help="predicates (open world), ground atoms or patterns, e.g. "
        "'Smokes,Cancer(Anna),Friends(Anna,x)'",
    )
    add_world_arguments(parser, alchemy_names=True)
    add_option(
        parser,
        "--method",
        owner=InferenceOptions,
        name="method",
        help="auto (default: exact where the component allows -- enumeration, else "
        "elimination -- else sampled, tempered where coupled), exact, mcsat, gibbs, "
        "tempering (parallel tempering) or map (the most probable world, MaxWalkSAT)",
    )
    for flag, method in (("-ms", "mcsat"), ("-p", "gibbs"), ("-a", "map")):
        parser.add_argument(
            flag,
            dest="method",
            action="store_const",
            const=method,
            help=f"--method {method} (Alchemy's {flag})",
        )
    parser.add_argument(
        "-m",
        dest="map_positive",
        action="store_true",
        help="--method map, writing only the atoms true in the MAP state (Alchemy's -m)",
    )
    add_option(
        parser,
        "--samples",
        "-maxSteps",
        owner=InferenceOptions,
        name="samples",
        type=int,
        metavar="N",
        help="samples over all chains (MC-SAT, Gibbs; default %(default)s)",
    )
    add_option(
        parser,
        "--chains",
        owner=InferenceOptions,
        name="chains",
        type=int,
        metavar="N",
        help="independent chains (default %(default)s)",
    )
    add_option(
        parser,
        "--burn-in",
        owner=InferenceOptions,
        name="burn_in",
        type=int,
        metavar="N",
        help="samples of each chain dropped before counting (default %(default)s)",
    )
    add_option(
        parser,
        "--seed",
        "-seed",
        owner=InferenceOptions,
        name="seed",
        type=int,
        metavar="N",
        help="random seed: the same seed gives the same samples (default: a fresh one)",
    )
    add_option(
        parser,
        "--exact-max-atoms",
        owner=InferenceOptions,
        name="exact_max_atoms",
        type=int,
        metavar="N",
        help="enumerate components with at most this many unknown atoms (default %(default)s)",
    )
    add_option(
        parser,
        "--exact-max-table",
        owner=InferenceOptions,
        name="exact_max_table",
        type=int,
        metavar="N",
        help="solve larger components exactly by variable elimination when no table of "
        "it exceeds N entries (default %(default)s; 0: sample them)",
    )
    add_option(
        parser,
        "--max-ground-literals",
        owner=GroundingOptions,
        name="max_literals",
        type=int,
        metavar="N",
        help="refuse to ground more than about N literals (default %(default)s); the "
        "estimate follows the evidence",
    )
    add_atom_limit(parser)
    parser.add_argument(
        "-o",
        "-r",
        "--output",
        type=Path,
        default=None,
        metavar="OUT",
        help="write the answer to OUT instead of stdout (Alchemy's -r)",
    )
    parser.add_argument(
        "--format",
        choices=("result", "json"),
        default="result",
        help="result: Alchemy's .result lines (default); json: marginals and diagnostics",
    )
    add_option(
        parser,
        "--strict",
        owner=InferenceOptions,
        name="strict",
        action="store_true",
        help="a sampled component that has not converged is an error (exit status 3; with "
        "--format json, a JSON error on stdout) instead of a warning",
    )
    parser.add_argument(
        "--unweighted-as-zero",
        action="store_true",
        help="infer with weight 0 for soft formulas written without a weight (by default "
        "they are an error, as in Alchemy: their weights are for mlncla learn to fill)",
    )
    parser.add_argument(
        "--explain",
        action="append",
        default=[],
        metavar="ATOM",
        help="explain one atom's probability, e.g. 'HasAffordance(Banjo,Play)'",
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    grounding = GroundingOptions(
        max_literals=args.max_ground_literals,
        max_atoms=args.max_ground_atoms,
        merge_formulas=True,
    )
    if args.output is not None:
        check_output(args.output)
    mln = load_mln(model_path(args.model, args.input))
    if args.map_positive:
        args.method = "map"
    queries = parse_query(args.query)
    predicates = list(dict.fromkeys(q.predicate for q in queries))
    queried_closed = sorted(set(predicates) & set(args.closed_world))
    if queried_closed:
        raise SemanticError(
            f"query predicate '{queried_closed[0]}' cannot be closed world (-cw)",
            hint="query predicates are always open world; drop it from -cw",
        )
    check_world_options(mln.signature, predicates, args.closed_world, args.open_world)
    evidence = load_evidence(
        mln,
        args.evidence,
        query=predicates,
        open_world=args.open_world,
        closed_world=args.closed_world,
        max_atoms=args.max_ground_atoms,
    )
    with (
        progress_bar("sampling") as progress,
        kernel_build_bar(),
        _json_error(args.format == "json"),
    ):
        result = infer(
            mln,
            evidence,
            query=queries,
            method=args.method,
            samples=args.samples,
            burn_in=args.burn_in,
            chains=args.chains,
            seed=args.seed,
            exact_max_atoms=args.exact_max_atoms,
            exact_max_table=args.exact_max_table,
            grounding=grounding,
            strict=args.strict,
            unweighted_as_zero=args.unweighted_as_zero,
            progress=progress,
        )
    explanations = [explain(result, atom) for atom in args.explain]
    if args.format == "json":
        d = result.diagnostics
        payload: dict[str, Any] = {
            "method": args.method,
            "marginals" if result.state is None else "map_state": (
                result.marginals()
                if result.state is None
                else dict(zip(result.names(), (int(v) for v in result.state), strict=True))
            ),
            "diagnostics": d.to_json(),
            "explanations": [
                {
                    "atom": e.atom,
                    "probability": e.probability,
                    "log_odds": e.log_odds,
                    "exact": e.exact,
                    "averaged_over": dict(e.averaged),
                    "terms": [
                        {"formula": t.text, "weight": t.weight, "contribution": t.contribution}
                        for t in e.terms
                    ],
                }
                for e in explanations
            ],
        }
        text = json.dumps(payload, indent=2) + "\n"
    else:
        text = result.format_result()
        if args.map_positive and result.state is not None:
            true_atoms = [n for n, v in zip(result.names(), result.state, strict=True) if v]
            text = "".join(f"{name}\n" for name in true_atoms)
    notes = [e.format() for e in explanations] if args.format == "result" else []
    print_answer(text, args.output, result.diagnostics.warnings, notes)
    return 0


@contextmanager
def _json_error(enabled: bool) -> Iterator[None]:
    """With ``--format json``, a convergence error is also a JSON object on stdout (the
    same keys as the service's error bodies), so that a script reading the answer there
    reads why there is none; ``main`` prints it on stderr and exits 3."""
    try:
        yield
    except ConvergenceError as error:
        if enabled:
            body = {
                "error": type(error).__name__,
                "message": error.message,
                "hint": error.hint,
                "text": str(error),
            }
            sys.stdout.write(json.dumps(body, indent=2) + "\n")
        raise
