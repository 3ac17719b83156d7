"""What a worker computes for a request: a query's answer (in one function, so that every
query option is passed to the learner in one place)."""

from __future__ import annotations

import time
from typing import Any

from mlncla.grounding import GroundingOptions
from mlncla.inference import explain
from mlncla.knowledge import CumulativeLearner
from mlncla.service.inputs import parse_evidence
from mlncla.service.schemas import (
    ExplanationBody,
    ExplanationTerm,
    QueryRequest,
    QueryResponse,
)

__all__ = ["compute_query"]


def compute_query(
    learner: CumulativeLearner, step: int, request: QueryRequest, grounding: GroundingOptions
) -> QueryResponse:
    """The answer to ``request`` from the knowledge of ``step`` (held by ``learner``),
    grounded within the budget ``grounding``.

    Raises
    ------
    MlnclaError
        Bad evidence or query (with ``name:line:col``), or the grounding budget exceeded.
    """
    started = time.perf_counter()
    database = parse_evidence(request.evidence, request.evidence_name)
    seed = {} if request.seed is None else {"seed": request.seed}
    result = learner.query(
        [database],
        query=request.query,
        method=request.method,
        grounding=grounding,
        closed_world=request.closed_world or (),
        open_world=request.open_world or (),
        **seed,
    )
    explanations = [_explanation(result, atom) for atom in request.explain]
    return QueryResponse(
        step=step,
        method=result.diagnostics.method,
        exact=bool(result.exact.all()),
        marginals=result.marginals(),
        explanations=explanations,
        wall_time=time.perf_counter() - started,
        warnings=list(result.diagnostics.warnings),
    )


def _explanation(result: Any, atom: str) -> ExplanationBody:
    found = explain(result, atom)
    return ExplanationBody(
        atom=found.atom,
        probability=found.probability,
        log_odds=found.log_odds,
        exact=found.exact,
        terms=[
            ExplanationTerm(text=t.text, weight=t.weight, contribution=t.contribution, hard=t.hard)
            for t in found.terms
        ],
        text=found.format(),
    )
