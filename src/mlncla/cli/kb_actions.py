"""What ``mlncla kb ACTION`` does, once :mod:`mlncla.cli.kb` has parsed its arguments: one
``run_ACTION(args) -> exit status`` per subcommand."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from mlncla.cli.options import check_output, predicate_list, print_answer, writing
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

__all__ = [
    "run_export",
    "run_history",
    "run_init",
    "run_learn",
    "run_query",
    "run_show",
    "run_undo",
    "run_verify",
]


def read_modes(path: Path | None, signature: Signature) -> tuple[str, ...]:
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


def run_init(args: argparse.Namespace) -> int:
    """Create the knowledge base from ``--mln`` (and learn ``--db`` as its first step)."""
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
        modes=read_modes(args.modes, mln.signature),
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


def run_learn(args: argparse.Namespace) -> int:
    """Learn one step: new formulas (``--mln``) and/or evidence (``--db``)."""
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


def run_query(args: argparse.Namespace) -> int:
    """Query the knowledge base's model on the given evidence."""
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
    notes = [e.format() for e in explanations] if args.format == "result" else []
    print_answer(text, args.output, result.diagnostics.warnings, notes)
    return 0


def run_show(args: argparse.Namespace) -> int:
    """Print the knowledge base: predicates, domains, categories and weights."""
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


def run_history(args: argparse.Namespace) -> int:
    """Print every step with its inputs' hashes."""
    with KnowledgeBase.open(args.kb) as kb:
        for entry in kb.history():
            what = entry.describe()
            inputs = ", ".join(f"{Path(n).name} {h[:12]}" for n, h in entry.inputs.items())
            print(f"{entry.number:>4}  {entry.created}  {entry.kind:<5}  {what}")
            if inputs:
                print(f"      inputs: {inputs}")
    return 0


def run_undo(args: argparse.Namespace) -> int:
    """Go back to the state after step ``--to`` (a new step: nothing is deleted)."""
    with KnowledgeBase.open(args.kb) as kb:
        number = kb.undo(args.to)
        print(f"step {number}: back to the state after step {args.to}")
    return 0


def run_export(args: argparse.Namespace) -> int:
    """Write the knowledge base's model as an .mln file or as JSON."""
    check_output(args.output)
    with KnowledgeBase.open(args.kb) as kb, writing(args.output):
        kb.export(args.output, format=args.format)
    print(f"wrote {args.output}")
    return 0


def run_verify(args: argparse.Namespace) -> int:
    """Check every step; exit status 0 if all is sound, 1 if not."""
    result = verify_file(args.kb)
    if args.format == "json":
        print(json.dumps(result.to_json(), indent=2))
    else:
        print_verification(result)
    return 0 if result.sound else 1


def print_verification(result: Verification) -> None:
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
