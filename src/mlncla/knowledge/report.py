"""What a learning step did, as plain data (stored in the knowledge base's history)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["FormulaChange", "StepReport", "kept_counts", "report_summary"]


@dataclass(frozen=True, slots=True)
class FormulaChange:
    """What one step did to one formula's triplet (weight w, evidence count z).

    Attributes
    ----------
    formula
        The formula, ``+`` constants filled in.
    category
        The index of its Knowledge Category.
    weight_before, count_before
        Its triplet before the step (``None``: the formula is new).
    weight_trained, count_step
        The weight trained on the step's evidence and the step's evidence count
        (``None``: not trained in this step).
    weight_after, count_after
        Its triplet after the strategy merged the two.
    kept
        What the strategy kept: ``"old"``, ``"new"``, ``"blend"``, ``"added"`` (a new
        formula) or ``"untrained"``.
    """

    formula: str
    category: int
    weight_before: float | None
    count_before: float | None
    weight_trained: float | None
    count_step: float | None
    weight_after: float
    count_after: float
    kept: str


_SHOWN = 6  # categories a repr names before it counts the rest


def _indices(values: tuple[int, ...]) -> str:
    shown = ", ".join(map(str, values[:_SHOWN]))
    more = len(values) - _SHOWN
    return (shown + (f" (+{more})" if more > 0 else "")) or "-"


@dataclass(frozen=True)
class StepReport:
    """What one MLN-CLA learning step did: returned by
    :meth:`CumulativeLearner.learn <mlncla.knowledge.CumulativeLearner.learn>` and by
    :meth:`KnowledgeBase.learn <mlncla.store.KnowledgeBase.learn>` (which also fills in
    ``step``, ``base`` and ``inputs``), and stored in a knowledge base's history.

    Attributes
    ----------
    mode
        ``"weights"`` (weight learning), ``"structure"`` (structure learning) or
        ``"none"`` (nothing to train on: e.g. only new formulas).
    known, unknown
        The step's ``predicates``, ``domains``, ``constants`` (per domain) and
        ``formulas`` that the Knowledge List held before, and those it did not.
    known_fraction
        The known share of the step's elements (structure learning needs
        ``LearnerConfig.structure_threshold``).
    categories_touched
        The categories trained on the step's evidence.
    categories_created
        New categories (a new domain set).
    categories_merged
        ``(merged away, into)`` pairs: categories whose domain set became a subset of
        another's.
    methods
        Per touched category: ``"discriminative"``, ``"generative"`` or ``"structure"``.
    categories_untrained
        Categories the step's predicates reach but that hold no atom of their query
        predicates (left as they were).
    formulas
        One :class:`FormulaChange` per formula of the touched or new categories.
    clauses_added
        Clauses a structure step learned.
    declarations_changed
        ``"P(a, b) -> P(a, b!)"`` per predicate whose ``!`` block the step changed.
    wall_time
        Seconds the step took.
    inputs
        Input name -> SHA-256 of its text (set by the knowledge base).
    step, base
        The step number it was stored as and the step it was computed on (``None``
        outside a knowledge base).

    Examples
    --------
    >>> report = StepReport("weights", {}, {}, 0.5, (1, 2), (), (), {1: "discriminative"})
    >>> report
    StepReport(weights learning, categories touched 1, 2, known fraction 0.50, 0 formulas, 0 ms)
    >>> StepReport.from_json(report.to_json()) == report
    True
    """

    mode: str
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
    inputs: dict[str, str] = field(default_factory=dict)
    step: int | None = None
    base: int | None = None

    def __repr__(self) -> str:
        # The full report holds every formula of the touched categories (hundreds of kB
        # for the affordance KB): the repr says what happened, in one short line.
        where = "" if self.step is None else f"step {self.step} on {self.base}: "
        kept = kept_counts({"kept": f.kept} for f in self.formulas)
        parts = [
            f"{where}{self.mode} learning",
            f"categories touched {_indices(self.categories_touched)}",
            f"known fraction {self.known_fraction:.2f}",
            f"{len(self.formulas):,} formulas"
            + (": " + ", ".join(f"{k} {v}" for k, v in kept.items()) if kept else ""),
        ]
        if self.categories_created:
            parts.append(f"new categories {_indices(self.categories_created)}")
        if self.clauses_added:
            parts.append(f"{len(self.clauses_added)} clauses added")
        parts.append(f"{self.wall_time * 1000:.0f} ms")
        text = f"StepReport({', '.join(parts)})"
        return text if len(text) <= 300 else text[:296] + "...)"

    def to_json(self) -> dict[str, Any]:
        """The report as JSON data (lists for tuples, string keys), as stored."""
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

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> StepReport:
        """The report :meth:`to_json` wrote (fields a older knowledge base did not store
        take their defaults).

        Raises
        ------
        KeyError, TypeError, ValueError
            ``data`` is no step report.
        """
        return cls(
            mode=data["mode"],
            known=dict(data["known"]),
            unknown=dict(data["unknown"]),
            known_fraction=float(data["known_fraction"]),
            categories_touched=tuple(data["categories_touched"]),
            categories_created=tuple(data["categories_created"]),
            categories_merged=tuple((int(a), int(b)) for a, b in data["categories_merged"]),
            methods={int(k): v for k, v in data["methods"].items()},
            categories_untrained=tuple(data.get("categories_untrained", ())),
            formulas=tuple(FormulaChange(**row) for row in data.get("formulas", ())),
            clauses_added=tuple(data.get("clauses_added", ())),
            clauses_retired=tuple(data.get("clauses_retired", ())),
            declarations_changed=tuple(data.get("declarations_changed", ())),
            wall_time=float(data.get("wall_time", 0.0)),
            inputs=dict(data.get("inputs", {})),
            step=data.get("step"),
            base=data.get("base"),
        )

    def summary(self) -> str:
        """One line, as ``mlncla kb learn`` and ``kb history`` print it."""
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
