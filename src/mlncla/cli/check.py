"""``mlncla check MODEL.mln [DB ...]``: parse, validate and summarise a model and evidence."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from mlncla.cli.commands import HELP
from mlncla.cli.options import predicate_list
from mlncla.model.evidence import Evidence, Truth
from mlncla.model.mln import MLN
from mlncla.syntax import format_formula, load_database, load_mln
from mlncla.syntax.printer import format_declaration, format_weight

__all__ = ["register", "summarise"]


def register(commands: Any) -> None:
    """Add ``mlncla check`` to ``commands`` (argparse's sub-parsers), its handler as the ``run``
    default."""
    parser = commands.add_parser(
        "check",
        help=HELP["check"],
        description="Parse MODEL.mln and the evidence databases, check them against each "
        "other, and summarise domains, predicates, formulas and evidence. Exit status 1 "
        "with a positioned message on bad input.",
    )
    parser.add_argument("model", type=Path, metavar="MODEL.mln", help="the model to check")
    parser.add_argument(
        "databases", type=Path, nargs="*", metavar="DB", help="evidence to check against it"
    )
    parser.add_argument(
        "-q",
        "--query",
        default="",
        metavar="PRED[,PRED]",
        help="query predicates (open world, as in inference)",
    )
    parser.add_argument(
        "--format", choices=("text", "json"), default="text", help="text (default) or json"
    )
    parser.set_defaults(run=run)


def summarise(
    model_path: Path, mln: MLN, evidence: Evidence, db_paths: list[Path]
) -> dict[str, Any]:
    """The summary as plain data (what ``--format json`` prints)."""
    sig_before = mln.signature
    sig = evidence.signature
    domains = []
    for d in sig.domains:
        before = len(sig_before.domain(d.name)) if sig_before.has_domain(d.name) else 0
        domains.append(
            {
                "name": d.name,
                "size": len(d),
                "declared": d.declared,
                "from_evidence": len(d) - before,
            }
        )
    predicates = [
        {
            "name": p.name,
            "declaration": format_declaration(p),
            "domains": list(p.domains),
            "block": p.block,
            "function": p.function,
            "world": "closed" if p.name in evidence.closed_world else "open",
        }
        for p in sig.predicates
    ]
    expanded = mln.with_signature(sig)
    sizes = expanded.template_sizes()
    templates = []
    for i, t in enumerate(mln.templates):
        templates.append(
            {
                "index": i + 1,
                "line": t.span.line if t.span is not None else None,
                "formula": format_formula(t.formula),
                "weight": t.weight,
                "hard": t.hard,
                "plus_variables": list(t.plus_variables),
                "formulas": sizes[i],
            }
        )
    listed: dict[str, dict[str, int]] = {
        p.name: {"true": 0, "false": 0, "unknown": 0} for p in sig.predicates
    }
    names = {Truth.TRUE: "true", Truth.FALSE: "false", Truth.UNKNOWN: "unknown"}
    for db in evidence.databases:
        for lit in db.literals:
            listed[lit.predicate][names[lit.truth]] += 1
    return {
        "model": str(model_path),
        "domains": domains,
        "predicates": predicates,
        "templates": templates,
        "formulas": len(expanded),
        "ground_atoms": evidence.index.size,
        "evidence": {
            "files": [
                {"path": str(path), "atoms": len(db)}
                for path, db in zip(db_paths, evidence.databases, strict=True)
            ],
            "atoms_per_predicate": {k: v for k, v in listed.items() if any(v.values())},
        },
    }


def _text(summary: dict[str, Any]) -> str:
    out = [f"model: {summary['model']}"]
    out.append(f"domains ({len(summary['domains'])}):")
    width = max((len(d["name"]) for d in summary["domains"]), default=4)
    for d in summary["domains"]:
        kind = "declared" if d["declared"] else "open"
        extra = f", {d['from_evidence']} from evidence" if d["from_evidence"] else ""
        out.append(f"  {d['name']:<{width}}  {d['size']:>6,}  {kind}{extra}")
    out.append(f"predicates ({len(summary['predicates'])}):")
    width = max((len(p["declaration"]) for p in summary["predicates"]), default=4)
    for p in summary["predicates"]:
        out.append(f"  {p['declaration']:<{width}}  {p['world']} world")
    templates = summary["templates"]
    out.append(f"formulas: {len(templates)} templates -> {summary['formulas']:,} formulas")
    if templates:
        out.append(f"  {'#':>3}  {'line':>5}  {'weight':>9}  {'formulas':>8}  formula")
        for t in templates:
            if t["hard"]:
                weight = "hard"
            elif t["weight"] is None:
                weight = "-"
            else:
                weight = format_weight(t["weight"])
            line = "" if t["line"] is None else str(t["line"])
            out.append(
                f"  {t['index']:>3}  {line:>5}  {weight:>9}  {t['formulas']:>8,}  {t['formula']}"
            )
    files = summary["evidence"]["files"]
    if files:
        shown = ", ".join(f"{Path(f['path']).name} ({f['atoms']:,} atoms)" for f in files)
        out.append(f"evidence: {shown}")
        rows = summary["evidence"]["atoms_per_predicate"]
        width = max((len(name) for name in rows), default=9)
        out.append(f"  {'predicate':<{width}}  {'true':>7}  {'false':>7}  {'unknown':>7}")
        for name, c in rows.items():
            out.append(f"  {name:<{width}}  {c['true']:>7,}  {c['false']:>7,}  {c['unknown']:>7,}")
    else:
        out.append("evidence: none")
    out.append(f"ground atoms: {summary['ground_atoms']:,}")
    out.append("ok")
    return "\n".join(out)


def run(args: argparse.Namespace) -> int:
    mln = load_mln(args.model)
    databases = [load_database(path) for path in args.databases]
    query = predicate_list(args.query)
    evidence = Evidence.from_databases(mln.signature, databases, query=query)
    summary = summarise(args.model, mln, evidence, list(args.databases))
    if args.format == "json":
        print(json.dumps(summary, indent=2))
    else:
        print(_text(summary))
    return 0
