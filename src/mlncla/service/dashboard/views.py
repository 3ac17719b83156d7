"""What the dashboard's pages show, as plain data computed from a knowledge base.

These functions run in the service's worker processes (each worker has the knowledge base
open): reading every step's history or knowledge of a large knowledge base takes seconds,
which the server's event loop must not spend. Their results are small and picklable.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from mlncla.knowledge import KnowledgeList
from mlncla.knowledge.knowledge_list import is_unit_key
from mlncla.knowledge.report import kept_counts
from mlncla.store import KnowledgeBase
from mlncla.syntax.printer import format_declaration, format_formula

__all__ = [
    "FormulaPage",
    "FormulaRow",
    "TimelineEntry",
    "Trajectories",
    "formula_page",
    "formula_rows",
    "knowledge_summary",
    "naive_trajectories",
    "sort_rows",
    "timeline",
    "trajectories",
]


@dataclass(frozen=True)
class FormulaRow:
    """One formula of the knowledge: its text (its identity across steps), category,
    weight (``inf`` when hard) and evidence count z."""

    formula: str
    category: int
    weight: float
    count: float


@dataclass(frozen=True)
class TimelineEntry:
    """One step as the timeline shows it: what it brought and what it changed."""

    number: int
    created: str
    kind: str
    base: int | None
    inputs: tuple[str, ...]  # input names (their hashes are in /history)
    brought: tuple[str, ...]  # lines: new predicates, domains, constants, formulas
    changed: tuple[str, ...]  # lines: mode, categories, what the strategy kept
    undone_by: tuple[int, ...]  # the undo steps that took this step back
    restores: int | None  # an undo step: the step it restored


def knowledge_summary(kb: KnowledgeBase, step: int | None = None) -> dict[str, Any]:
    """The summary page's figures for ``step`` (default: the last)."""
    number, knowledge = kb.snapshot(step)
    config = kb.config
    return {
        "step": number,
        "path": str(kb.path),
        "strategy": config.strategy,
        "query": list(config.query),
        "predicates": [format_declaration(p) for p in knowledge.signature.predicates],
        "domains": [(d.name, len(d.constants)) for d in knowledge.signature.domains],
        "categories": [
            {
                "index": c.index,
                "domains": sorted(c.domains),
                "templates": [
                    format_formula(t.formula) + ("." if t.hard else "") for t in c.templates
                ],
                "triplets": len(c.triplets),
            }
            for c in knowledge.categories
        ],
        "formulas": knowledge.triplet_count(),
    }


def formula_rows(knowledge: KnowledgeList) -> list[FormulaRow]:
    """Every formula of every category, in the knowledge's order. A category's unit
    clause (its own weight of ``P(a1, a2)``) is named with the category, since several
    categories may each hold one of the same predicate."""
    rows = []
    for category in knowledge.categories:
        mln, keys = knowledge.to_mln([category.index])
        for key, formula, weight, hard in zip(
            keys, mln.formulas, mln.weights, mln.hard, strict=True
        ):
            text = format_formula(formula.formula)
            if is_unit_key(key):
                text += f"  [unit of category {category.index}]"
            triplet = category.triplets.get(key)
            rows.append(
                FormulaRow(
                    formula=text + ("." if hard else ""),
                    category=category.index,
                    weight=math.inf if hard else float(weight),
                    count=0.0 if triplet is None else triplet.count,
                )
            )
    return rows


# A committed step never changes, so its rows are kept (per worker; the newest few).
_ROWS: dict[tuple[str, int], list[FormulaRow]] = {}
_KEPT_STEPS = 16


def knowledge_formulas(kb: KnowledgeBase, step: int | None = None) -> tuple[int, list[FormulaRow]]:
    """``(step, rows)``: the formulas of one step (default: the last)."""
    number = kb.step if step is None else step
    key = (str(kb.path), number)
    if key not in _ROWS:
        number, knowledge = kb.snapshot(number)
        _ROWS[key] = formula_rows(knowledge)
        while len(_ROWS) > _KEPT_STEPS:
            del _ROWS[next(iter(_ROWS))]
    return number, _ROWS[key]


SORT_KEYS = ("formula", "category", "weight", "count")


def sort_rows(
    rows: Sequence[FormulaRow], *, sort: str, descending: bool, text: str, category: int | None
) -> list[FormulaRow]:
    """The rows whose formula contains ``text`` (case-insensitive) and that belong to
    ``category`` (all when ``None``), sorted by the column ``sort`` (ties: formula text).

    >>> rows = [FormulaRow("A(x)", 1, 0.5, 2.0), FormulaRow("B(x)", 2, -1.0, 3.0)]
    >>> [r.formula for r in sort_rows(rows, sort="weight", descending=False, text="",
    ...                               category=None)]
    ['B(x)', 'A(x)']
    >>> [r.formula for r in sort_rows(rows, sort="formula", descending=False, text="b",
    ...                               category=None)]
    ['B(x)']
    """
    wanted = text.strip().lower()
    chosen = [
        r
        for r in rows
        if wanted in r.formula.lower() and (category is None or r.category == category)
    ]
    chosen.sort(key=lambda r: r.formula)  # stable sorts: the text breaks ties
    chosen.sort(key=lambda r: getattr(r, sort), reverse=descending)
    return chosen


def timeline(kb: KnowledgeBase) -> list[TimelineEntry]:
    """Every step, oldest first, with the undo steps that took it back."""
    entries = kb.history()
    undone: dict[int, list[int]] = {}
    for entry in entries:
        if entry.kind == "undo":
            for number in range(entry.report["to"] + 1, entry.number):
                undone.setdefault(number, []).append(entry.number)
    return [
        TimelineEntry(
            number=e.number,
            created=e.created,
            kind=e.kind,
            base=e.base,
            inputs=tuple(e.inputs),
            brought=_brought(e.report) if e.kind == "learn" else (),
            changed=_changed(e.report) if e.kind == "learn" else (),
            undone_by=tuple(undone.get(e.number, ())),
            restores=e.report["to"] if e.kind == "undo" else None,
        )
        for e in entries
    ]


def _brought(report: dict[str, Any]) -> tuple[str, ...]:
    unknown = report["unknown"]
    lines = []
    if unknown.get("predicates"):
        lines.append("new predicates: " + ", ".join(unknown["predicates"]))
    if unknown.get("domains"):
        lines.append("new domains: " + ", ".join(unknown["domains"]))
    for domain, constants in sorted(unknown.get("constants", {}).items()):
        if constants:
            shown = ", ".join(constants[:8]) + (", ..." if len(constants) > 8 else "")
            lines.append(f"{len(constants)} new {domain} constants: {shown}")
    if unknown.get("formulas"):
        lines.append(f"{len(unknown['formulas'])} new formulas")
    lines.append(f"known fraction {report['known_fraction']:.2f}")
    return tuple(lines)


def _changed(report: dict[str, Any]) -> tuple[str, ...]:
    lines = [f"{report['mode']} learning in {report['wall_time']:.2f} s"]
    if report["categories_touched"]:
        methods = report.get("methods", {})
        lines.append(
            "trained categories: "
            + ", ".join(
                f"{c} ({methods[str(c)]})" if str(c) in methods else str(c)
                for c in report["categories_touched"]
            )
        )
    if report["categories_created"]:
        lines.append("new categories: " + ", ".join(map(str, report["categories_created"])))
    for merged, into in report["categories_merged"]:
        lines.append(f"category {merged} merged into {into}")
    kept = kept_counts(report["formulas"])
    if kept:
        lines.append("weights kept: " + ", ".join(f"{k} {v}" for k, v in kept.items()))
    if report["clauses_added"]:
        lines.append(f"{len(report['clauses_added'])} clauses added by structure learning")
    return tuple(lines)


@dataclass(frozen=True)
class Trajectories:
    """The weights of chosen formulas after every step 0 to ``last``."""

    last: int
    series: dict[str, list[float | None]]  # None where the formula did not exist
    undos: dict[int, int]  # undo step -> the step it restored


def trajectories(kb: KnowledgeBase, formulas: Sequence[str]) -> Trajectories:
    """The weight of each of ``formulas`` after every step, ``None`` where the formula
    did not exist (yet, or any more), and the undo steps.

    Read from the steps' reports, not by rebuilding every step's knowledge (0.3 s a
    step): a learning step's report lists every formula of every category it changed,
    with its weight after the step; an undo restores the weights of an earlier step.
    Only step 0 (and a step of another kind) is read as knowledge.
    """
    wanted = set(formulas)

    def weights_of(step: int) -> dict[str, float]:
        _, rows = knowledge_formulas(kb, step)
        return {r.formula: r.weight for r in rows if r.formula in wanted}

    states = [weights_of(0)]
    undos: dict[int, int] = {}
    for entry in kb.history(1):
        if entry.kind == "undo":
            undos[entry.number] = entry.report["to"]
            states.append(states[entry.report["to"]])
        elif entry.kind == "learn":
            current = dict(states[-1])
            for row in entry.report["formulas"]:
                for name in _row_names(row):
                    if name in wanted:
                        current[name] = row["weight_after"]
            states.append(current)
        else:
            states.append(weights_of(entry.number))
    series = {f: [state.get(f) for state in states] for f in formulas}
    return Trajectories(len(states) - 1, series, undos)


def _row_names(row: dict[str, Any]) -> tuple[str, ...]:
    """The names :func:`formula_rows` may give the formula of a report's row."""
    text = row["formula"]
    return (text, f"{text}  [unit of category {row['category']}]")


def naive_trajectories(kb: KnowledgeBase, formulas: Sequence[str]) -> Trajectories:
    """:func:`trajectories` from every step's knowledge (its test oracle)."""
    wanted = set(formulas)
    series: dict[str, list[float | None]] = {f: [] for f in formulas}
    last = kb.step
    for number in range(last + 1):
        _, rows = knowledge_formulas(kb, number)
        weights = {r.formula: r.weight for r in rows if r.formula in wanted}
        for formula, values in series.items():
            values.append(weights.get(formula))
    undos = {e.number: e.report["to"] for e in kb.history() if e.kind == "undo"}
    return Trajectories(last, series, undos)


@dataclass(frozen=True)
class FormulaPage:
    """One page of the formulas table: the step shown, how many formulas it has, how many pass the
    filter, the rows of the page, and the step's category indices."""

    step: int
    total: int  # formulas of the step
    matching: int  # formulas that pass the filter
    rows: tuple[FormulaRow, ...]  # the page shown
    categories: tuple[int, ...]


def formula_page(kb: KnowledgeBase, query: dict[str, Any]) -> FormulaPage:
    """The formulas of step ``query["step"]`` (``None``: the last) filtered by the text
    ``query["text"]`` and the category ``query["category"]``, sorted by
    ``query["sort"]`` (``query["descending"]``), rows ``offset`` to ``offset + limit``."""
    step, rows = knowledge_formulas(kb, query["step"])
    chosen = sort_rows(
        rows,
        sort=query["sort"],
        descending=query["descending"],
        text=query["text"],
        category=query["category"],
    )
    start = query["offset"]
    return FormulaPage(
        step=step,
        total=len(rows),
        matching=len(chosen),
        rows=tuple(chosen[start : start + query["limit"]]),
        categories=tuple(sorted({r.category for r in rows})),
    )
