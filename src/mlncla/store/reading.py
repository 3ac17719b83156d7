"""Answering from a step of a knowledge base: ``query``, ``explain``, ``export`` and the
step's :class:`CumulativeLearner`, kept for the next queries (a base class of
:class:`~mlncla.store.KnowledgeBase`)."""

from __future__ import annotations

import json
import threading
from abc import ABC, abstractmethod
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mlncla.inference import InferenceResult
from mlncla.inference.explain import Explanation
from mlncla.knowledge.config import LearnerConfig
from mlncla.knowledge.cumulative import CumulativeLearner, StepEvidence
from mlncla.knowledge.knowledge_list import KnowledgeList
from mlncla.model.evidence import Evidence
from mlncla.options import OptionError
from mlncla.store.serialize import knowledge_to_json
from mlncla.syntax import format_mln, save_mln

__all__ = ["StepReading"]

_CACHED_LEARNERS = 2  # steps whose learner (and its query MLN) queries reuse


class StepReading(ABC):
    """How :class:`~mlncla.store.KnowledgeBase` answers from one of its steps."""

    _lock: threading.Lock
    _learners: dict[int, CumulativeLearner]

    @property
    @abstractmethod
    def config(self) -> LearnerConfig:
        """The learning configuration stored at creation (provided by the knowledge base)."""
        ...

    @abstractmethod
    def knowledge(self, step: int | None = None) -> KnowledgeList:
        """The Knowledge List after ``step`` (default: the last step; provided by the knowledge
        base)."""
        ...

    @abstractmethod
    def snapshot(self, step: int | None = None) -> tuple[int, KnowledgeList]:
        """``(number, knowledge)`` of one step (default: the last; provided by the
        knowledge base)."""
        ...

    def learner(self, step: int | None = None) -> CumulativeLearner:
        """A :class:`CumulativeLearner` over the knowledge after ``step`` (default: the
        last step), kept for the next queries of that step.

        Raises
        ------
        KnowledgeBaseError
            There is no step ``step``.
        """
        number, knowledge = self.snapshot(step)
        with self._lock:
            learner = self._learners.get(number)
        if learner is None or learner.knowledge is not knowledge:
            learner = CumulativeLearner(knowledge, self.config)
            with self._lock:
                self._learners[number] = learner
                while len(self._learners) > _CACHED_LEARNERS:
                    del self._learners[min(self._learners)]
        return learner

    def query(
        self,
        evidence: Evidence | StepEvidence,
        *,
        query: Sequence[str] | None = None,
        step: int | None = None,
        **options: Any,
    ) -> InferenceResult:
        """Marginals of the query predicates given ``evidence``, from the knowledge after
        ``step`` (default: the last step): the arguments of
        :meth:`CumulativeLearner.query <mlncla.knowledge.CumulativeLearner.query>`.

        The result's ``diagnostics`` say how each answer was computed and, for sampled
        components, how well the chains converged (``rhat``, ``effective_samples``).

        Raises
        ------
        OptionError
            A bare string where a sequence is expected.
        UndeclaredPredicateError, SemanticError
            An unknown predicate (with the closest name), or a bad world assumption.
        KnowledgeBaseError
            There is no step ``step``.
        """
        return self.learner(step).query(evidence, query=query, **options)

    def explain(
        self,
        evidence: Evidence | StepEvidence,
        atom: str,
        *,
        query: Sequence[str] | None = None,
        step: int | None = None,
        **options: Any,
    ) -> Explanation:
        """Why ``atom`` (spaced in any way) has its probability given ``evidence``: the
        ground formulas that pull it up or down. The other arguments are :meth:`query`'s.

        Raises
        ------
        InferenceError
            ``atom`` is not a query atom of the answer (with the closest ones).
        """
        return self.learner(step).explain(evidence, atom, query=query, **options)

    def export(
        self, path: str | Path | None = None, *, format: str = "mln", step: int | None = None
    ) -> str:
        """The knowledge after ``step`` (default: the last) as ``.mln`` text, every
        ``+`` template expanded and weighted (which Alchemy reads), or as JSON
        (``format="json"``); written to ``path`` too if one is given.

        Raises
        ------
        OptionError
            ``format`` is neither ``"mln"`` nor ``"json"``.
        OSError
            ``path`` cannot be written.
        """
        if format not in ("mln", "json"):
            raise OptionError(
                f"format must be one of 'mln', 'json', got {format!r}",
                hint="export(format='mln') or export(format='json')",
            )
        knowledge = self.knowledge(step)
        if format == "json":
            text = json.dumps(knowledge_to_json(knowledge), indent=2) + "\n"
            if path is not None:
                Path(path).write_text(text, encoding="utf-8")
            return text
        mln = knowledge.to_mln()[0]
        if path is not None:
            save_mln(mln, path)  # (which also keeps its parse for the next load_mln)
        return format_mln(mln, expand=True)
