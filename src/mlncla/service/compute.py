"""What a worker computes for a request: a query's answer (in one function, so that every
query option is passed to the learner in one place)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from mlncla.grounding import GroundingOptions
from mlncla.inference import Diagnostics, explain
from mlncla.inference.convergence import RHAT_LIMIT
from mlncla.knowledge import CumulativeLearner
from mlncla.service.inputs import parse_evidence
from mlncla.service.schemas import (
    Convergence,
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
        convergence=_convergence(result.diagnostics),
    )


def _convergence(diagnostics: Diagnostics) -> Convergence:
    """The convergence figures of :meth:`Diagnostics.to_json`, typed."""
    rhat = diagnostics.rhat[np.isfinite(diagnostics.rhat)]
    ess = diagnostics.effective_samples[np.isfinite(diagnostics.effective_samples)]
    max_rhat = float(rhat.max()) if len(rhat) else None
    return Convergence(
        exact_components=diagnostics.exact_components,
        sampled_components=diagnostics.sampled_components,
        samples=diagnostics.samples,
        chains=diagnostics.chains,
        max_rhat=max_rhat,
        min_effective_samples=float(ess.min()) if len(ess) else None,
        converged=max_rhat is None or max_rhat <= RHAT_LIMIT,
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
