"""The HTTP JSON service over one knowledge base (FastAPI; OpenAPI docs at ``/docs``).

Writers (``POST /steps``, ``POST /undo``) go one at a time through a lock, and every step
is a serialisable store transaction, so other processes may write the same file too.
Readers answer from one consistent snapshot: the knowledge of the step that was last
when the request started (a committed step never changes). Every
:class:`~mlncla.errors.MlnclaError` becomes a JSON error body with the CLI's message and
position (see :mod:`mlncla.service.errors`), and a failed request changes nothing.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import OrderedDict
from collections.abc import AsyncIterator, Awaitable, Callable, MutableMapping
from contextlib import asynccontextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from fastapi import FastAPI, HTTPException, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, PlainTextResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from mlncla.errors import MlnclaError
from mlncla.inference import explain
from mlncla.knowledge import CumulativeLearner, KnowledgeList
from mlncla.knowledge.report import kept_counts
from mlncla.options import Integer, validate
from mlncla.service.errors import error_body, status_of
from mlncla.service.inputs import (
    ServiceInputError,
    ServiceNotFoundError,
    evidence_text,
    parse_evidence,
    parse_formulas,
)
from mlncla.service.schemas import (
    CategoryInfo,
    ErrorBody,
    ExplanationBody,
    ExplanationTerm,
    Health,
    HistoryPage,
    KnowledgeSummary,
    LearnRequest,
    QueryRequest,
    QueryResponse,
    StepEntry,
    TripletBody,
    TripletPage,
    UndoRequest,
    UndoResponse,
)
from mlncla.store import KnowledgeBase, StoreOptions, knowledge_to_json
from mlncla.syntax import format_mln
from mlncla.syntax.printer import format_declaration, format_formula
from mlncla.version import __version__

__all__ = ["RequestTooLargeError", "ServiceOptions", "create_app"]

log = logging.getLogger(__name__)

_ERRORS: dict[int | str, dict[str, Any]] = {
    code: {"model": ErrorBody, "description": text}
    for code, text in [
        (400, "bad input: the message gives the position and the fix"),
        (404, "no such step or category"),
        (409, "the step's base is no longer the last step"),
        (413, "the request body is too large"),
        (422, "the request body does not match the schema"),
        (503, "the knowledge base is locked or read-only"),
    ]
}


_DESCRIPTION = """
Evidence is Alchemy `.db` text or a JSON list of ground atoms (item *i* is line *i + 1*);
formulas are `.mln` text, parsed against the knowledge base's declarations. Name them
(`evidence_name`, `formulas_name`) and errors point at `name:line:col`, exactly as
`mlncla kb learn` does for a file of that name.

Every step is one serialisable transaction: a step is computed on the last step (its
*base*) and recomputed if another writer got there first, or refused with 409 if the
request pinned its `base`. A bad request is a 4xx answer with an `ErrorBody` (message,
hint, file, line, column, and `text`, what the CLI prints) and changes nothing.
"""


class RequestTooLargeError(MlnclaError, ValueError):
    """A request body is larger than ``ServiceOptions.max_body_bytes``."""


@dataclass(frozen=True, kw_only=True)
class ServiceOptions:
    """max_body_bytes: the largest request body accepted (413 above it); query_cache:
    how many deterministic query answers are remembered (per step; 0 disables)."""

    max_body_bytes: int = 8 * 2**20
    query_cache: int = 256
    query_threads: int = 1
    store: StoreOptions = field(default_factory=StoreOptions)

    def __post_init__(self) -> None:
        validate(
            self,
            max_body_bytes=Integer(low=1),
            query_cache=Integer(low=0),
            query_threads=Integer(low=1),
        )


class _BodyLimit:
    """ASGI middleware: refuse bodies above the limit, by header or while they stream in."""

    def __init__(self, app: Any, limit: int) -> None:
        self.app = app
        self.limit = limit

    async def __call__(
        self,
        scope: MutableMapping[str, Any],
        receive: Callable[[], Awaitable[MutableMapping[str, Any]]],
        send: Callable[[MutableMapping[str, Any]], Awaitable[None]],
    ) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = dict(scope["headers"]).get(b"content-length")
        received = 0

        async def limited() -> MutableMapping[str, Any]:
            nonlocal received
            if declared is not None and declared.isdigit() and int(declared) > self.limit:
                raise self._too_large(int(declared))
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.limit:
                    raise self._too_large(received)
            return message

        await self.app(scope, limited, send)

    def _too_large(self, size: int) -> HTTPException:
        error = RequestTooLargeError(
            f"the request body has {size:,} bytes, more than the limit of {self.limit:,}",
            hint="send the evidence in several smaller steps, or start the service with a "
            "larger --max-body",
        )
        return HTTPException(413, detail=error_body(error))


def create_app(path: str | Path, options: ServiceOptions | None = None) -> FastAPI:
    """The service over the knowledge base at ``path`` (opened now, closed at shutdown).

    Raises
    ------
    KnowledgeBaseError
        If there is no knowledge base at ``path``.
    """
    options = options or ServiceOptions()
    kb = KnowledgeBase.open(path, options=options.store)
    writer = threading.Lock()
    cache: OrderedDict[tuple[Any, ...], QueryResponse] = OrderedDict()
    cache_lock = threading.Lock()
    # Queries computed at once: more only share the interpreter lock, and slow down a
    # learning step running beside them as much as each other.
    computing = threading.Semaphore(options.query_threads)

    @asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        yield
        kb.close()

    app = FastAPI(
        title="mlncla knowledge base",
        version=__version__,
        summary="Cumulative learning (MLN-CLA) and zero-shot queries over one knowledge base",
        description=_DESCRIPTION,
        lifespan=lifespan,
        responses=_ERRORS,
    )
    app.add_middleware(_BodyLimit, limit=options.max_body_bytes)

    @app.exception_handler(MlnclaError)
    async def mlncla_error(_: Request, error: MlnclaError) -> JSONResponse:
        return JSONResponse(error_body(error), status_code=status_of(error))

    @app.exception_handler(StarletteHTTPException)
    async def http_error(_: Request, error: StarletteHTTPException) -> JSONResponse:
        if isinstance(error.detail, dict):
            return JSONResponse(error.detail, status_code=error.status_code)
        body = error_body(MlnclaError(str(error.detail)))
        body["error"] = "HTTPError"
        return JSONResponse(body, status_code=error.status_code, headers=error.headers)

    @app.exception_handler(Exception)
    async def internal_error(_: Request, error: Exception) -> JSONResponse:
        log.error("internal error", exc_info=error)
        body = error_body(
            MlnclaError(
                f"internal error: {type(error).__name__}: {error}",
                hint="this is a bug in mlncla, not in the request; the server log has the "
                "traceback (please report it). A step is stored whole or not at all: "
                "GET /history shows whether it was",
            )
        )
        body["error"] = "InternalError"
        return JSONResponse(body, status_code=500)

    @app.exception_handler(RequestValidationError)
    async def validation_error(_: Request, error: RequestValidationError) -> JSONResponse:
        problems = [f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in error.errors()[:5]]
        body = error_body(
            ServiceInputError(
                "the request does not match the schema: " + "; ".join(problems),
                hint="see the request schemas at /docs",
            )
        )
        return JSONResponse(body, status_code=422)

    @app.get("/health")
    def health() -> Health:
        """Liveness, the version and the knowledge base's last step."""
        return Health(status="ok", version=__version__, knowledge_base=str(kb.path), step=kb.step)

    @app.post("/steps", status_code=201)
    def learn(request: LearnRequest, report: _Detail = "summary") -> dict[str, Any]:
        """One learning step (a transaction): new evidence, new formulas, or both. Returns
        the step's report, with the ``step`` it became and the ``base`` it was computed on;
        ``report=full`` adds every formula's weights and counts before and after."""
        if request.evidence is None and request.formulas is None:
            raise ServiceInputError(
                "a learning step needs evidence, formulas or both",
                hint='send {"evidence": [...]} and/or {"formulas": "..."}',
            )
        signature = kb.knowledge().signature
        inputs: dict[str, str] = {}
        mln = None
        if request.formulas is not None:
            mln = parse_formulas(request.formulas, request.formulas_name, signature)
            inputs[request.formulas_name] = request.formulas
        databases = []
        if request.evidence is not None:
            databases.append(parse_evidence(request.evidence, request.evidence_name))
            inputs[request.evidence_name] = evidence_text(request.evidence, request.evidence_name)
        with writer:
            data = kb.learn(mln, databases, inputs=inputs, base=request.base)
        return data if report == "full" else _summary(data)

    learners: dict[int, CumulativeLearner] = {}  # per step: what it prepares is reused

    def learner_at(step: int, knowledge: KnowledgeList) -> CumulativeLearner:
        with cache_lock:
            learner = learners.get(step)
            if learner is None:
                learner = learners[step] = CumulativeLearner(knowledge, kb.config)
                while len(learners) > 2:
                    del learners[min(learners)]
        return learner

    def cached(key: tuple[Any, ...]) -> QueryResponse | None:
        with cache_lock:
            hit = cache.get(key)
            if hit is None:
                return None
            cache.move_to_end(key)
        return hit.model_copy(update={"cached": True})

    @app.post("/query")
    def query(request: QueryRequest) -> QueryResponse:
        """Marginals of the query predicates given the evidence (exact where possible),
        with optional explanations (which ground formulas pull each atom up or down)."""
        step, knowledge = kb.snapshot()
        text = evidence_text(request.evidence, request.evidence_name)
        key = (step, text, request.evidence_name, *_query_key(request))
        hit = cached(key)
        if hit is not None:
            return hit
        with computing:
            hit = cached(key)  # computed by the query this one waited for
            if hit is not None:
                return hit
            started = time.perf_counter()
            database = parse_evidence(request.evidence, request.evidence_name)
            learner = learner_at(step, knowledge)
            seed = {} if request.seed is None else {"seed": request.seed}
            result = learner.query(
                [database],
                query=request.query,
                method=request.method,
                closed_world=request.closed_world or (),
                open_world=request.open_world or (),
                **seed,
            )
            explanations = [_explanation(result, atom) for atom in request.explain]
            answer = QueryResponse(
                step=step,
                method=result.diagnostics.method,
                exact=bool(result.exact.all()),
                marginals=result.marginals(),
                explanations=explanations,
                wall_time=time.perf_counter() - started,
                warnings=list(result.diagnostics.warnings),
            )
            if options.query_cache and (answer.exact or request.seed is not None):
                with cache_lock:  # before the next waiting query looks
                    cache[key] = answer
                    while len(cache) > options.query_cache:
                        cache.popitem(last=False)
        return answer

    @app.get("/knowledge")
    def knowledge(step: int | None = Query(None, ge=0)) -> KnowledgeSummary:
        """Predicates, domains and categories (their templates and triplet counts)."""
        number, current = kb.snapshot(step)
        return KnowledgeSummary(
            step=number,
            strategy=kb.config.strategy,
            predicates=[format_declaration(p) for p in current.signature.predicates],
            domains={d.name: list(d.constants) for d in current.signature.domains},
            categories=[
                CategoryInfo(
                    index=c.index,
                    domains=sorted(c.domains),
                    templates=[
                        format_formula(t.formula) + ("." if t.hard else "") for t in c.templates
                    ],
                    triplets=len(c.triplets),
                )
                for c in current.categories
            ],
        )

    @app.get("/knowledge/categories/{index}/triplets")
    def triplets(
        index: int,
        step: int | None = Query(None, ge=0),
        offset: int = Query(0, ge=0),
        limit: int = Query(100, ge=1, le=10_000),
    ) -> TripletPage:
        """One category's triplets (formula, weight w, evidence count z), a page at a time."""
        number, current = kb.snapshot(step)
        if index not in {c.index for c in current.categories}:
            valid = ", ".join(str(c.index) for c in current.categories)
            raise ServiceNotFoundError(
                f"no knowledge category {index} at step {number}",
                hint=f"valid categories: {valid}",
            )
        category = current.category(index)
        mln, keys = current.to_mln([index])
        rows = [
            TripletBody(
                formula=format_formula(f.formula),
                weight=category.triplets[key].weight,
                count=category.triplets[key].count,
            )
            for key, f in zip(
                keys[offset : offset + limit], mln.formulas[offset : offset + limit], strict=True
            )
        ]
        return TripletPage(
            step=number, category=index, total=len(keys), offset=offset, triplets=rows
        )

    @app.get("/history")
    def history(
        offset: int = Query(0, ge=0),
        limit: int = Query(100, ge=1, le=10_000),
        report: _Detail = "summary",
    ) -> HistoryPage:
        """The steps from number ``offset`` on: kind, base step, input hashes, report."""
        entries = kb.history(offset, limit)
        return HistoryPage(
            last=kb.step,
            steps=[
                StepEntry(
                    number=e.number,
                    created=e.created,
                    kind=e.kind,
                    base=e.base,
                    inputs=e.inputs,
                    report=e.report if report == "full" else _summary(e.report),
                )
                for e in entries
            ],
        )

    @app.post("/undo", status_code=201)
    def undo(request: UndoRequest) -> UndoResponse:
        """Restore the state after step ``to``, as a new step (history is never rewritten)."""
        with writer:
            number = kb.undo(request.to, base=request.base)
        return UndoResponse(step=number, to=request.to)

    @app.get("/export", response_model=None)
    def export(
        format: Literal["mln", "json"] = "mln", step: int | None = Query(None, ge=0)
    ) -> PlainTextResponse | dict[str, Any]:
        """The knowledge as an expanded ``.mln`` (as ``mlncla kb export``) or as JSON."""
        _, current = kb.snapshot(step)
        if format == "json":
            return knowledge_to_json(current)
        return PlainTextResponse(format_mln(current.to_mln()[0], expand=True))

    return app


_Detail = Literal["summary", "full"]


def _summary(report: dict[str, Any]) -> dict[str, Any]:
    """A step's report without the per-formula rows (hundreds of kB for the affordance
    KB), which are counted by what the strategy kept instead.

    >>> _summary({"mode": "weights", "formulas": [{"kept": "new"}, {"kept": "untrained"}]})
    {'mode': 'weights', 'formulas_kept': {'new': 1}}
    """
    if "formulas" not in report:
        return report
    summary = {k: v for k, v in report.items() if k != "formulas"}
    summary["formulas_kept"] = kept_counts(report["formulas"])
    return summary


def _query_key(request: QueryRequest) -> tuple[Any, ...]:
    names = None if request.query is None else tuple(request.query)
    worlds = (tuple(request.closed_world or ()), tuple(request.open_world or ()))
    return (names, tuple(request.explain), request.method, request.seed, *worlds)


def _explanation(result: Any, atom: str) -> ExplanationBody:
    found = explain(result, atom.replace(" ", ""))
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
