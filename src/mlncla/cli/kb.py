"""``mlncla kb ...``: a persistent MLN-CLA knowledge base on disk."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from mlncla.cli import kb_actions as actions
from mlncla.cli.commands import HELP
from mlncla.cli.options import (
    add_atom_limit,
    add_option,
    add_world_arguments,
    predicate_list,
)
from mlncla.knowledge import LearnerConfig
from mlncla.store import StoreOptions

__all__ = ["register"]


def _threshold(text: str) -> float | None:
    return None if text.lower() in ("none", "off") else float(text)


def register(commands: Any) -> None:
    """Add ``mlncla kb`` and its subcommands (``init``, ``learn``, ``query``, ``show``,
    ``history``, ``undo``, ``export``, ``verify``) to ``commands`` (argparse's sub-parsers),
    each subcommand's handler as its ``run`` default."""
    kb = commands.add_parser(
        "kb",
        help=HELP["kb"],
        description="Create a knowledge base from an MLN, feed it new formulas and evidence "
        "step by step (each step is one transaction), query it, inspect and undo steps.",
    )
    sub = kb.add_subparsers(dest="kb_command", metavar="ACTION", required=True)

    init = sub.add_parser("init", help="create a knowledge base from an MLN")
    init.add_argument("kb", type=Path, metavar="KB", help="the knowledge base file to create")
    init.add_argument(
        "--mln", type=Path, required=True, metavar="MODEL.mln", help="the initial model"
    )
    learner = init.add_argument_group("how its steps learn (stored with the knowledge base)")
    add_option(
        learner,
        "--strategy",
        owner=LearnerConfig,
        name="strategy",
        help="how a trained weight is merged with the stored one (default %(default)s)",
    )
    add_option(
        learner,
        "--query",
        owner=LearnerConfig,
        name="query",
        type=predicate_list,
        metavar="PRED[,PRED]",
        help="query predicates: categories with one are trained discriminatively on them",
    )
    add_option(
        learner,
        "--count-mode",
        owner=LearnerConfig,
        name="count_mode",
        help="evidence count z: predicate (the paper's, default) or literal",
    )
    add_option(
        learner,
        "--structure-threshold",
        owner=LearnerConfig,
        name="structure_threshold",
        type=_threshold,
        metavar="F|none",
        help="structure-learn when this fraction of a step's elements is known "
        "(default %(default)s)",
    )
    add_option(
        learner,
        "--structure-min-atoms",
        owner=LearnerConfig,
        name="structure_min_atoms",
        type=int,
        metavar="N",
        help="structure-learn only on steps of at least N ground atoms (default %(default)s)",
    )
    add_option(
        learner,
        "--structure-max-scored",
        owner=LearnerConfig,
        name="structure_max_scored",
        type=int,
        metavar="N",
        help="candidate clauses a structure step may score (default %(default)s; 0: no limit)",
    )
    add_option(
        learner,
        "--prior-mean",
        owner=LearnerConfig,
        name="prior_mean",
        help="centre each formula's training prior on its stored weight (default, as Alchemy's "
        "learnwts on a category written out with its weights) or on zero",
    )
    add_option(
        learner,
        "--prior-stdev",
        owner=LearnerConfig,
        name="prior_stdev",
        type=float,
        metavar="S",
        help="training prior stdev (default 2 discriminative, 100 generative)",
    )
    add_option(
        learner,
        "--unit-clauses",
        owner=LearnerConfig,
        name="unit_clauses",
        action=argparse.BooleanOptionalAction,
        help="train a unit clause per query predicate in each category, as Alchemy's "
        "learnwts does (default: off: each category then learns the base rate on its own and "
        "the query sums them, which costs calibration; see docs/results.md)",
    )
    add_option(
        learner,
        "--training",
        owner=LearnerConfig,
        name="training",
        help="how a step trains the categories it touches: category (each alone, the paper's), "
        "joint (together, the others fixed), online (a few AdaGrad steps) or osl (online "
        "structure learning, docs/osl.md); default: the strategy's own (laplace, "
        "laplace-full: joint; online: online; the others: category)",
    )
    init.add_argument(
        "--modes",
        type=Path,
        default=None,
        metavar="MODES",
        help="osl: mode declarations, one 'mode Pred(+, #)' per line (docs/osl.md)",
    )
    init.add_argument(
        "--db",
        type=Path,
        action="append",
        default=[],
        metavar="TRAIN.db",
        help="initial evidence, learned as step 1 (and what --functional auto looks at)",
    )
    init.add_argument(
        "--functional",
        default="none",
        metavar="P,Q|auto|none",
        help="properties with exactly one value per object, declared '!' (their last "
        "argument): named, or auto: those every object of the initial evidence (--db) has "
        "exactly one value of; none (default): the declarations as the MLN writes them",
    )
    init.set_defaults(run=actions.run_init)

    learn = sub.add_parser("learn", help="one learning step: new formulas, evidence or both")
    learn.add_argument("kb", type=Path, metavar="KB", help="the knowledge base")
    learn.add_argument(
        "--mln",
        type=Path,
        default=None,
        metavar="NEW.mln",
        help="new formulas (and declarations), read against the knowledge base's declarations",
    )
    learn.add_argument(
        "--db",
        type=Path,
        action="append",
        default=[],
        metavar="STEP.db",
        help="the step's evidence (repeatable)",
    )
    learn.add_argument(
        "--format",
        choices=("text", "json"),
        default="text",
        help="text: one summary line (default); json: the whole step report",
    )
    add_option(
        learn,
        "--wait",
        owner=StoreOptions,
        name="timeout",
        type=_seconds,
        metavar="SECONDS",
        help="wait up to SECONDS for another writer's lock on a busy KB (default %(default)s; "
        "0: fail at once)",
    )
    learn.set_defaults(run=actions.run_learn)

    query = sub.add_parser("query", help="marginals of query predicates given evidence")
    query.add_argument("kb", type=Path, metavar="KB", help="the knowledge base")
    query.add_argument(
        "-e",
        "--evidence",
        type=Path,
        action="append",
        required=True,
        metavar="EV.db",
        help="the evidence: what is known of the objects asked about (repeatable)",
    )
    query.add_argument(
        "-q",
        "--query",
        type=predicate_list,
        default=None,
        metavar="PRED[,PRED]",
        help="query predicates (default: the knowledge base's)",
    )
    query.add_argument(
        "--explain",
        action="append",
        default=[],
        metavar="ATOM",
        help="explain one atom's probability, e.g. 'HasAffordance(Mug, Grasp)' (repeatable)",
    )
    add_world_arguments(query)
    query.add_argument(
        "-o",
        "--output",
        type=Path,
        default=None,
        metavar="OUT",
        help="write the answer to OUT instead of stdout",
    )
    add_atom_limit(query)
    query.add_argument(
        "--format",
        choices=("result", "json"),
        default="result",
        help="result: Alchemy's .result lines (default); json: marginals and diagnostics",
    )
    query.set_defaults(run=actions.run_query)

    show = sub.add_parser("show", help="categories, domain sets and triplets (w, z)")
    show.add_argument("kb", type=Path, metavar="KB", help="the knowledge base")
    show.add_argument(
        "--format",
        choices=("text", "json"),
        default="text",
        help="text (default) or json (the whole Knowledge List)",
    )
    show.set_defaults(run=actions.run_show)

    history = sub.add_parser("history", help="the steps so far")
    history.add_argument("kb", type=Path, metavar="KB", help="the knowledge base")
    history.set_defaults(run=actions.run_history)

    undo = sub.add_parser("undo", help="go back to the state after step N")
    undo.add_argument("kb", type=Path, metavar="KB", help="the knowledge base")
    undo.add_argument(
        "--to", type=int, required=True, metavar="N", help="the step whose state to restore"
    )
    undo.set_defaults(run=actions.run_undo)

    export = sub.add_parser("export", help="write the knowledge as an .mln (or JSON)")
    export.add_argument("kb", type=Path, metavar="KB", help="the knowledge base")
    export.add_argument(
        "-o", "--output", type=Path, required=True, metavar="OUT", help="the file to write"
    )
    export.add_argument(
        "--format",
        choices=("mln", "json"),
        default="mln",
        help="mln: every formula with its weight, '+' templates expanded (default); json",
    )
    export.set_defaults(run=actions.run_export)

    _register_verify(sub)


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value >= 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a number of seconds >= 0, got {text!r}")
    return value


def _register_verify(sub: Any) -> None:
    verify = sub.add_parser(
        "verify",
        help="check every step of a knowledge base (checksums, decoding, rebuilding)",
        description="Run SQLite's quick check, then check every step: its checksum, that "
        "it decodes and that its knowledge rebuilds from the snapshots and deltas. Exit "
        "status 0 only if all is sound, 1 if anything is damaged.",
    )
    verify.add_argument("kb", type=Path, metavar="KB", help="the knowledge base")
    verify.add_argument(
        "--format", choices=("text", "json"), default="text", help="text (default) or json"
    )
    verify.set_defaults(run=actions.run_verify)
