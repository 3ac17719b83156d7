"""A knowledge base's history, as read back: one :class:`HistoryEntry` per step."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Any

from mlncla.knowledge.report import StepReport, report_summary

__all__ = ["HistoryEntry", "digest"]


def digest(text: str) -> str:
    """The SHA-256 of ``text`` (UTF-8), as the history records inputs."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class HistoryEntry:
    """One step of a knowledge base's history.

    Attributes
    ----------
    number
        The step's number (0: the creation).
    created
        When it was written (ISO 8601, UTC).
    kind
        ``"init"``, ``"learn"`` or ``"undo"``.
    inputs
        Input name -> SHA-256 of its text.
    report
        As stored (JSON data): a learning step's :class:`StepReport` (see
        :attr:`step_report`), ``{"to": n}`` for an undo, ``{"templates": n}`` for init.
    base
        The step it was computed on (``None`` for step 0).
    """

    number: int
    created: str
    kind: str
    inputs: dict[str, str]
    report: dict[str, Any]
    base: int | None = None

    @property
    def step_report(self) -> StepReport | None:
        """A learning step's report, typed (``None`` for the other kinds)."""
        if self.kind != "learn":
            return None
        return StepReport.from_json({**self.report, "step": self.number, "base": self.base})

    def describe(self) -> str:
        """What the step did, in one line (as ``mlncla kb history`` prints it)."""
        if self.kind == "learn":
            return report_summary(self.report)
        if self.kind == "undo":
            return f"back to the state after step {self.report['to']}"
        return f"created from an MLN with {self.report.get('templates', '?')} templates"
