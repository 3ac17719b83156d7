"""What a learning step did, as plain data (stored in the knowledge base's history)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["FormulaChange", "StepReport"]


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
    methods: dict[int, str]  # per touched category: discriminative / generative / structure
    # reached by the step's predicates but without any atom of their query predicates
    categories_untrained: tuple[int, ...] = ()
    formulas: tuple[FormulaChange, ...] = ()
    clauses_added: tuple[str, ...] = ()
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
        return data

    def summary(self) -> str:
        changed = [f for f in self.formulas if f.kept != "untrained"]
        kept: dict[str, int] = {}
        for f in changed:
            kept[f.kept] = kept.get(f.kept, 0) + 1
        unknown = sum(
            len(v) if isinstance(v, list | tuple) else sum(len(x) for x in v.values())
            for v in self.unknown.values()
        )
        parts = [
            f"{self.mode} step: {len(self.categories_touched)} categories touched "
            f"({', '.join(str(c) for c in self.categories_touched) or '-'}), "
            f"known fraction {self.known_fraction:.2f}, {unknown} unknown elements",
            "kept: "
            + (", ".join(f"{k} {v}" for k, v in sorted(kept.items())) or "nothing trained"),
        ]
        if self.categories_created:
            parts.append(f"new categories: {', '.join(map(str, self.categories_created))}")
        if self.categories_merged:
            parts.append("merged: " + ", ".join(f"{a} into {b}" for a, b in self.categories_merged))
        if self.clauses_added:
            parts.append(f"clauses added: {len(self.clauses_added)}")
        parts.append(f"{self.wall_time * 1000:.1f} ms")
        return "; ".join(parts)
