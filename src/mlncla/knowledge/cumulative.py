"""The cumulative learner: a Knowledge List in memory, learning from a stream of steps
(:func:`~mlncla.knowledge.learner.learning_step`) and answering queries from it.

:class:`~mlncla.store.KnowledgeBase` has the same ``learn`` / ``query`` / ``explain``
methods over a knowledge base on disk; both read their inputs through
:func:`step_inputs` and :func:`query_evidence`, so they take the same forms.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from typing import Any

from mlncla.errors import MlnclaError
from mlncla.inference import InferenceResult, infer
from mlncla.inference.assumptions import check_world_options
from mlncla.inference.explain import Explanation, explain
from mlncla.knowledge.config import LearnerConfig
from mlncla.knowledge.elements import working_signature
from mlncla.knowledge.knowledge_list import KnowledgeList
from mlncla.knowledge.learner import learning_step
from mlncla.knowledge.report import StepReport
from mlncla.model.evidence import Database, Evidence
from mlncla.model.mln import MLN
from mlncla.model.signature import Signature
from mlncla.options import OptionError, sequence
from mlncla.syntax import parse_mln
from mlncla.syntax.runtime_evidence import evidence_databases

__all__ = ["CumulativeLearner", "StepEvidence", "query_evidence", "step_inputs"]

# What a step's or a query's evidence may be: databases, or ground literals as strings.
StepEvidence = Database | Sequence[Database] | Sequence[str]


def step_inputs(
    signature: Signature,
    mln: MLN | None,
    evidence: StepEvidence | None,
    formulas: str | None,
) -> tuple[MLN | None, list[Database]]:
    """A step's MLN and databases: ``formulas`` (``.mln`` text) is parsed against
    ``signature``, so a new rule over known predicates needs no declarations.

    Raises
    ------
    OptionError
        Both ``mln`` and ``formulas``, or evidence of the wrong kind (a bare string).
    MlnSyntaxError, SemanticError
        ``formulas`` does not parse or does not fit the declarations.
    """
    if formulas is not None:
        if mln is not None:
            raise OptionError(
                "a step takes mln= or formulas=, not both",
                hint="put the rules in one of them (formulas= is .mln text)",
            )
        if not isinstance(formulas, str):
            raise OptionError(
                f"formulas must be .mln text (a str), got {type(formulas).__name__}",
                hint="pass an MLN object as mln= instead",
            )
        mln = parse_mln(formulas, path="<formulas>", signature=signature)
    databases = [] if evidence is None else evidence_databases(evidence)
    return mln, databases


def query_evidence(evidence: Evidence | StepEvidence) -> Evidence | list[Database]:
    """A query's evidence: an :class:`Evidence` as it is, anything else as databases.

    Raises
    ------
    OptionError
        A bare string, or items that are neither databases nor ground literals.
    """
    return evidence if isinstance(evidence, Evidence) else evidence_databases(evidence)


class CumulativeLearner:
    """Holds a Knowledge List and learns from a stream of steps (MLN-CLA, in memory).

    Parameters
    ----------
    knowledge
        The Knowledge List to start from (see :meth:`from_mln`).
    config
        How steps learn (strategy, query predicates, priors, ...).

    Examples
    --------
    >>> from mlncla.syntax import parse_database, parse_mln
    >>> mln = parse_mln("object = {Ball}\\nShape(object, shape)\\nAff(object, action)\\n"
    ...                 "Shape(o, +s) => Aff(o, +a)")
    >>> learner = CumulativeLearner.from_mln(mln, LearnerConfig(query=("Aff",)))
    >>> db = parse_database("Shape(Ball, Round)\\nAff(Ball, Throw)")
    >>> report = learner.learn(evidence=db)
    >>> report.mode, report.unknown["constants"]
    ('weights', {'shape': ['Round'], 'action': ['Throw']})
    >>> round(learner.query(["Shape(Cup, Round)"]).probability("Aff(Cup, Throw)"), 3)
    0.739
    """

    def __init__(self, knowledge: KnowledgeList, config: LearnerConfig) -> None:
        self._knowledge = knowledge
        self.config = config
        # Steps from several threads are applied one after another: each reads the
        # knowledge the previous one wrote (without the lock, concurrent steps overwrite
        # each other's results).
        self._lock = threading.Lock()
        self._query_memo: tuple[KnowledgeList, MLN] | None = None

    def __repr__(self) -> str:
        return f"CumulativeLearner({self.config.describe()}; {self._knowledge!r})"

    def __getstate__(self) -> dict[str, object]:
        state = self.__dict__.copy()
        del state["_lock"]
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)
        self._lock = threading.Lock()

    @classmethod
    def from_mln(cls, mln: MLN, config: LearnerConfig | None = None) -> CumulativeLearner:
        """A learner whose Knowledge List holds ``mln``'s declarations and formulas
        (sorted into categories by domain set).

        Raises
        ------
        OptionError
            ``config`` is not a :class:`LearnerConfig`.
        """
        config = config or LearnerConfig()
        if not isinstance(config, LearnerConfig):
            raise OptionError(
                f"config must be a LearnerConfig, got {type(config).__name__}",
                hint="pass LearnerConfig(query=(...), strategy=...)",
            )
        return cls(KnowledgeList.from_mln(mln, config.strategy_object), config)

    @property
    def knowledge(self) -> KnowledgeList:
        """The current Knowledge List."""
        return self._knowledge

    def learn(
        self,
        mln: MLN | None = None,
        evidence: StepEvidence | None = None,
        *,
        formulas: str | None = None,
    ) -> StepReport:
        """One learning step (see :func:`~mlncla.knowledge.learner.learning_step`); the
        state changes only on success.

        Parameters
        ----------
        mln
            New declarations and formulas, as an MLN.
        evidence
            A :class:`Database`, a sequence of them, or ground literals as strings
            (``["IsA(Mug,Container)", "!HasAffordance(Mug,Sit)"]``).
        formulas
            New rules as ``.mln`` text, parsed against the Knowledge List's
            declarations (instead of ``mln``).

        Returns
        -------
        StepReport
            What the step did.

        Raises
        ------
        OptionError
            A bare string as evidence, or both ``mln`` and ``formulas``.
        MlnclaError
            Bad input (an undeclared predicate, a conflicting declaration...); nothing
            is changed.
        """
        with self._lock:
            mln, databases = step_inputs(self._knowledge.signature, mln, evidence, formulas)
            knowledge, report = learning_step(self._knowledge, self.config, mln, databases)
            self._knowledge = knowledge
        return report

    def to_mln(self) -> MLN:
        """The whole Knowledge List as one MLN (all categories, current weights)."""
        return self._knowledge.to_mln()[0]

    def _query_mln(self) -> MLN:
        """The query MLN over the model's own constants, built once per Knowledge List."""
        knowledge = self._knowledge
        memo = self._query_memo
        if memo is None or memo[0] is not knowledge:
            full = knowledge.to_mln()[0]
            memo = (
                knowledge,
                full.with_signature(working_signature(full.signature, full.templates)),
            )
            self._query_memo = memo
        return memo[1]

    def query(
        self,
        evidence: Evidence | StepEvidence,
        *,
        query: Sequence[str] | None = None,
        closed_world: Sequence[str] = (),
        open_world: Sequence[str] = (),
        **options: Any,
    ) -> InferenceResult:
        """Marginals of the query predicates given ``evidence`` (exact where possible).

        Only the evidence's own objects are grounded (open domains keep just the
        constants formulas mention), as Alchemy does with a model that declares none.
        ``closed_world`` / ``open_world`` override the world assumption of evidence
        predicates (see :mod:`mlncla.inference.assumptions`); the result's
        ``diagnostics.warnings`` say which was taken where an object lacks a property.

        Parameters
        ----------
        evidence
            An :class:`Evidence`, a :class:`Database`, a sequence of them, or ground
            literals as strings.
        query
            Query predicates (default: the configuration's).
        **options
            :class:`~mlncla.inference.InferenceOptions` by name (``method="mcsat"``).

        Raises
        ------
        OptionError
            A bare string where a sequence is expected.
        UndeclaredPredicateError, SemanticError
            An unknown predicate (with the closest name), a closed query predicate, or
            one both open and closed.
        """
        names = list(
            self.config.query if query is None else sequence(query, "query", of="predicate names")
        )
        if not names:
            raise MlnclaError("no query predicates", hint="pass query=[...] or configure them")
        closed_world = sequence(closed_world, "closed_world", of="predicate names")
        open_world = sequence(open_world, "open_world", of="predicate names")
        mln = self._query_mln()
        check_world_options(mln.signature, names, closed_world, open_world)
        given = query_evidence(evidence)
        if isinstance(given, Evidence):  # its world settings, over the model's signature
            wanted = given.query | frozenset(names)
            given = Evidence.from_databases(
                mln.signature,
                given.databases,
                query=wanted,
                open_world=(given.open_world - wanted - set(closed_world)) | set(open_world),
                closed_world=(given.closed_world - wanted - set(open_world)) | set(closed_world),
            )
        elif closed_world or open_world:
            given = Evidence.from_databases(
                mln.signature,
                given,
                query=names,
                open_world=open_world,
                closed_world=closed_world,
            )
        return infer(mln, given, query=names, **options)

    def explain(
        self,
        evidence: Evidence | StepEvidence,
        atom: str,
        *,
        query: Sequence[str] | None = None,
        **options: Any,
    ) -> Explanation:
        """Why ``atom`` has its probability given ``evidence``: the ground formulas that
        pull it up or down (see :func:`~mlncla.inference.explain`). ``atom`` may be
        spaced in any way; the other arguments are :meth:`query`'s.

        Raises
        ------
        InferenceError
            ``atom`` is not a query atom of the answer (with the closest ones).
        """
        return explain(self.query(evidence, query=query, **options), atom)
