"""What a learning step did, as plain data (stored in the knowledge base's history)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["FormulaChange", "StepReport", "kept_counts", "report_summary"]


@dataclass(frozen=True, slots=True)
class FormulaChange:
    formula: str  # the formula, '+' constants filled in
    category: int
    weight_before: float | None  # None: the formula is new
    count_before: float | None
    weight_trained: float | None  # None: not trained in this step
    count_step: float | None
    weight_after: float
    count_after: float
    kept: str  # "old", "new", "blend", "added" (new formula) or "untrained"


@dataclass(frozen=True)
class StepReport:
    mode: str  # "weights", "structure" or "none" (nothing to train on)
    known: dict[str, Any]
    unknown: dict[str, Any]
    known_fraction: float
    categories_touched: tuple[int, ...]
    categories_created: tuple[int, ...]
    categories_merged: tuple[tuple[int, int], ...]  # (merged away, into)
    methods: dict[int, str]  # per touched category: discriminative / generative / structure / osl
    # reached by the step's predicates but without any atom of their query predicates
    categories_untrained: tuple[int, ...] = ()
    formulas: tuple[FormulaChange, ...] = ()
    clauses_added: tuple[str, ...] = ()
    clauses_retired: tuple[str, ...] = ()  # osl: clauses trained to |w| < its threshold
    # "P(a, b) -> P(a, b!)" per predicate whose '!' (functional block) the step changed
    declarations_changed: tuple[str, ...] = ()
    wall_time: float = 0.0
    inputs: dict[str, str] = field(default_factory=dict)  # name -> sha256 of the input text

    def to_json(self) -> dict[str, Any]:
        data = {name: getattr(self, name) for name in self.__dataclass_fields__}
        data["formulas"] = [
            {name: getattr(f, name) for name in FormulaChange.__slots__} for f in self.formulas
        ]
        data["methods"] = {str(k): v for k, v in self.methods.items()}
        data["categories_merged"] = [list(pair) for pair in self.categories_merged]
        data["categories_touched"] = list(self.categories_touched)
        data["categories_created"] = list(self.categories_created)
        data["categories_untrained"] = list(self.categories_untrained)
        data["clauses_added"] = list(self.clauses_added)
        data["clauses_retired"] = list(self.clauses_retired)
        data["declarations_changed"] = list(self.declarations_changed)
        return data

    def summary(self) -> str:
        return report_summary(self.to_json())


def kept_counts(formulas: Iterable[Mapping[str, Any]]) -> dict[str, int]:
    """How many formulas the strategy kept in each way (untrained ones left out)."""
    kept: dict[str, int] = {}
    for row in formulas:
        if row["kept"] != "untrained":
            kept[row["kept"]] = kept.get(row["kept"], 0) + 1
    return dict(sorted(kept.items()))


def report_summary(report: Mapping[str, Any]) -> str:
    """One line for a step's report (as JSON data: in memory or from a knowledge base)."""
    unknown = report["unknown"]
    new_constants = sum(len(v) for v in unknown["constants"].values())
    kept = kept_counts(report["formulas"])
    touched = report["categories_touched"]
    parts = [
        f"{report['mode']} learning",
        f"categories touched {', '.join(map(str, touched)) or '-'}",
        f"unknown: {len(unknown['predicates'])} predicates, {len(unknown['domains'])} domains, "
        f"{new_constants} constants (known fraction {report['known_fraction']:.2f})",
        "kept " + (", ".join(f"{k} {v}" for k, v in kept.items()) or "nothing"),
    ]
    if report["categories_created"]:
        parts.append(f"new categories {', '.join(map(str, report['categories_created']))}")
    if report["categories_merged"]:
        merged = ", ".join(f"{a} into {b}" for a, b in report["categories_merged"])
        parts.append(f"merged {merged}")
    if report["clauses_added"]:
        parts.append(f"{len(report['clauses_added'])} clauses added")
    if report.get("clauses_retired"):
        parts.append(f"{len(report['clauses_retired'])} clauses retired")
    if report.get("declarations_changed"):
        parts.append(f"declarations changed: {', '.join(report['declarations_changed'])}")
    parts.append(f"{report['wall_time'] * 1000:.0f} ms")
    return "; ".join(parts)
