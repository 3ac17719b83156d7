"""``mlncla kb ...``: a persistent MLN-CLA knowledge base on disk."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from mlncla.cli.commands import HELP
from mlncla.cli.options import (
    add_atom_limit,
    add_option,
    add_world_arguments,
    check_output,
    predicate_list,
    write_output,
    writing,
)
from mlncla.cli.progress import kernel_build_bar
from mlncla.errors import InputFileError
from mlncla.grounding import GroundingOptions
from mlncla.inference import explain
from mlncla.knowledge import LearnerConfig
from mlncla.knowledge.functional import declare_functional
from mlncla.model.signature import Signature
from mlncla.store import KnowledgeBase, StoreOptions, Verification, knowledge_to_json, verify_file
from mlncla.structure.modes import parse_modes, resolve_modes
from mlncla.syntax import load_database, load_mln
from mlncla.syntax.printer import format_declaration, format_formula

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
    init.set_defaults(run=_init)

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
    learn.set_defaults(run=_learn)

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
    query.set_defaults(run=_query)

    show = sub.add_parser("show", help="categories, domain sets and triplets (w, z)")
    show.add_argument("kb", type=Path, metavar="KB", help="the knowledge base")
    show.add_argument(
        "--format",
        choices=("text", "json"),
        default="text",
        help="text (default) or json (the whole Knowledge List)",
    )
    show.set_defaults(run=_show)

    history = sub.add_parser("history", help="the steps so far")
    history.add_argument("kb", type=Path, metavar="KB", help="the knowledge base")
    history.set_defaults(run=_history)

    undo = sub.add_parser("undo", help="go back to the state after step N")
    undo.add_argument("kb", type=Path, metavar="KB", help="the knowledge base")
    undo.add_argument(
        "--to", type=int, required=True, metavar="N", help="the step whose state to restore"
    )
    undo.set_defaults(run=_undo)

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
    export.set_defaults(run=_export)

    _register_verify(sub)


def _read_modes(path: Path | None, signature: Signature) -> tuple[str, ...]:
    """The mode lines of ``path``, checked (errors name the file, line and column)."""
    if path is None:
        return ()
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise InputFileError(
            f"cannot read the modes file {path}: {error.strerror or error}",
            hint="check the path given to --modes",
        ) from error
    modes = parse_modes(text, str(path))
    resolve_modes(modes, signature)
    return tuple(mode.format() for mode in modes)


def _init(args: argparse.Namespace) -> int:
    mln = load_mln(args.mln)
    databases = [load_database(path) for path in args.db]
    spec = args.functional.strip()
    mln = declare_functional(
        mln, spec if spec.lower() in ("auto", "none") else predicate_list(spec), databases
    )
    config = LearnerConfig(
        strategy=args.strategy,
        query=tuple(args.query),
        count_mode=args.count_mode,
        structure_threshold=args.structure_threshold,
        structure_min_atoms=args.structure_min_atoms,
        structure_max_scored=args.structure_max_scored,
        prior_mean=args.prior_mean,
        prior_stdev=args.prior_stdev,
        unit_clauses=args.unit_clauses,
        training=args.training,
        modes=_read_modes(args.modes, mln.signature),
    )
    with KnowledgeBase.create(args.kb, mln, config) as kb:
        knowledge = kb.knowledge()
        functional = [
            format_declaration(p) for p in mln.signature.predicates if p.block is not None
        ]
        print(
            f"created {args.kb}: {len(knowledge.categories)} categories, "
            f"{knowledge.triplet_count():,} formulas; {config.describe()}; "
            f"functional: {', '.join(functional) or 'none'}"
        )
        if databases:
            inputs = {str(p): p.read_text(encoding="utf-8") for p in args.db}
            report = kb.learn(evidence=databases, inputs=inputs)
            print(f"step {report.step}: {report.summary()}")
    return 0


def _learn(args: argparse.Namespace) -> int:
    options = StoreOptions(timeout=args.wait)
    with KnowledgeBase.open(args.kb, options=options) as kb:
        signature = kb.knowledge().signature
        mln = load_mln(args.mln, signature=signature) if args.mln is not None else None
        databases = [load_database(path) for path in args.db]
        inputs = {
            str(p): p.read_text(encoding="utf-8")
            for p in [*([args.mln] if args.mln else []), *args.db]
        }
        report = kb.learn(mln, databases, inputs=inputs)
        if args.format == "json":
            print(json.dumps(report.to_json(), indent=2))
        else:
            print(f"step {report.step}: {report.summary()}")
    return 0


def _query(args: argparse.Namespace) -> int:
    if args.output is not None:
        check_output(args.output)
    grounding = GroundingOptions(max_atoms=args.max_ground_atoms, merge_formulas=True)
    with KnowledgeBase.open(args.kb) as kb, kernel_build_bar():
        databases = [load_database(path) for path in args.evidence]
        result = kb.query(
            databases,
            query=args.query,
            grounding=grounding,
            closed_world=args.closed_world,
            open_world=args.open_world,
        )
    explanations = [explain(result, atom) for atom in args.explain]
    text = result.format_result()
    if args.format == "json":
        payload = {
            "marginals": result.marginals(),
            "warnings": list(result.diagnostics.warnings),
            "diagnostics": result.diagnostics.to_json(),
            "explanations": [
                {"atom": e.atom, "text": e.format(), "averaged_over": dict(e.averaged)}
                for e in explanations
            ],
        }
        text = json.dumps(payload, indent=2) + "\n"
    if args.output is not None:
        write_output(args.output, text)
    else:
        sys.stdout.write(text)
    for warning in result.diagnostics.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    if args.format == "result":
        for e in explanations:
            print(e.format(), file=sys.stderr)
    return 0


def _show(args: argparse.Namespace) -> int:
    with KnowledgeBase.open(args.kb) as kb:
        knowledge = kb.knowledge()
        step = kb.step
        config = kb.config
    if args.format == "json":
        print(json.dumps(knowledge_to_json(knowledge), indent=2))
        return 0
    print(f"knowledge base {args.kb} at step {step}")
    print(f"learning: {config.describe()}")
    print(f"predicates ({len(knowledge.signature.predicates)}):")
    for p in knowledge.signature.predicates:
        print(f"  {format_declaration(p)}{'  (functional)' if p.block is not None else ''}")
    print(f"domains ({len(knowledge.signature.domains)}):")
    for d in knowledge.signature.domains:
        print(f"  {d.name:<16} {len(d):>6,} constants")
    print(f"categories ({len(knowledge.categories)}):")
    for c in knowledge.categories:
        mln, keys = knowledge.to_mln([c.index])
        domains = ", ".join(sorted(c.domains))
        print(f"  [{c.index}] domains {{{domains}}}: {len(c.triplets):,} triplets")
        for t in c.templates:
            print(f"      template  {format_formula(t.formula)}{'.' if t.hard else ''}")
        for key, f in zip(keys, mln.formulas, strict=True):
            triplet = c.triplets[key]
            print(
                f"      w={triplet.weight:+.6f}  z={triplet.count:g}  {format_formula(f.formula)}"
            )
    return 0


def _history(args: argparse.Namespace) -> int:
    with KnowledgeBase.open(args.kb) as kb:
        for entry in kb.history():
            what = entry.describe()
            inputs = ", ".join(f"{Path(n).name} {h[:12]}" for n, h in entry.inputs.items())
            print(f"{entry.number:>4}  {entry.created}  {entry.kind:<5}  {what}")
            if inputs:
                print(f"      inputs: {inputs}")
    return 0


def _undo(args: argparse.Namespace) -> int:
    with KnowledgeBase.open(args.kb) as kb:
        number = kb.undo(args.to)
        print(f"step {number}: back to the state after step {args.to}")
    return 0


def _export(args: argparse.Namespace) -> int:
    check_output(args.output)
    with KnowledgeBase.open(args.kb) as kb, writing(args.output):
        kb.export(args.output, format=args.format)
    print(f"wrote {args.output}")
    return 0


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
    verify.set_defaults(run=_verify)


def _verify(args: argparse.Namespace) -> int:
    result = verify_file(args.kb)
    if args.format == "json":
        print(json.dumps(result.to_json(), indent=2))
    else:
        _print_verification(result)
    return 0 if result.sound else 1


def _print_verification(result: Verification) -> None:
    for problem in result.problems:
        print(f"damaged: {problem}")
    for step in result.steps:
        state = "ok" if step.sound else f"DAMAGED: {step.problem}"
        print(f"{step.number:>4}  {step.kind:<5}  {step.stored:<16}  {state}")
    checks = "checksums, " if result.checksummed else ""
    if result.sound:
        print(
            f"{result.path}: sound: quick check, {checks}decoding and rebuilding of all "
            f"{len(result.steps)} steps passed"
        )
        return
    damaged = result.damaged_steps
    steps = f"step{'s' if len(damaged) > 1 else ''} {', '.join(map(str, damaged))}"
    where = [*(["the file"] if result.problems else []), *([steps] if damaged else [])]
    print(f"{result.path}: damaged ({' and '.join(where) or 'no steps'})")
    if not result.checksummed:
        print("(schema older than version 5: its steps have no checksums yet)")
