"""The HTTP JSON service over one knowledge base (FastAPI; OpenAPI docs at ``/docs``).

Queries and learning steps are computed by worker processes (:mod:`mlncla.service.pool`),
each within a time limit and cancelled when the client goes away; the event loop only
routes, so ``/health`` answers at once whatever runs. Writers (``POST /steps``,
``POST /undo``) go one at a time through a lock, and every step is a serialisable store
transaction, so other processes may write the same file too. Readers answer from one
consistent snapshot: the knowledge of the step that was last when the request started
(a committed step never changes). Every
:class:`~mlncla.errors.MlnclaError` becomes a JSON error body with the CLI's message and
position (see :mod:`mlncla.service.errors`), and a failed request changes nothing.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any, Literal, cast

from anyio import to_thread
from fastapi import FastAPI, Query, Request
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import PlainTextResponse
from pydantic import BaseModel

from mlncla.knowledge.report import kept_counts
from mlncla.service.answers import Answers
from mlncla.service.calls import Call
from mlncla.service.dashboard import PAGES, Dashboard
from mlncla.service.handlers import add_error_handlers
from mlncla.service.inputs import ServiceInputError, ServiceNotFoundError, evidence_text
from mlncla.service.middleware import BodyLimit, Guard, RequestTooLargeError
from mlncla.service.options import ServiceOptions
from mlncla.service.pool import WorkerPool
from mlncla.service.schemas import (
    MAX_INTEGER,
    CategoryInfo,
    ErrorBody,
    Health,
    HistoryPage,
    InitReport,
    KnowledgeSummary,
    LearnRequest,
    QueryRequest,
    QueryResponse,
    StepEntry,
    StepKind,
    StepResponse,
    TripletBody,
    TripletPage,
    UndoReport,
    UndoRequest,
    UndoResponse,
)
from mlncla.service.worker import LearnTask, QueryTask
from mlncla.store import HistoryEntry, KnowledgeBase, knowledge_to_json
from mlncla.syntax import format_mln
from mlncla.syntax.printer import format_declaration, format_formula
from mlncla.version import __version__

__all__ = ["KnowledgeService", "RequestTooLargeError", "ServiceOptions", "create_app"]

log = logging.getLogger(__name__)

_ERRORS: dict[int | str, dict[str, Any]] = {
    code: {"model": ErrorBody, "description": text}
    for code, text in [
        (400, "bad input: the message gives the position and the fix"),
        (401, "a bearer token is needed (or the one sent is wrong)"),
        (404, "no such step or category"),
        (409, "the step's base is no longer the last step"),
        (413, "the request body is too large"),
        (422, "the request body does not match the schema"),
        (503, "the knowledge base is locked or read-only"),
        (504, "the request did not finish within its time limit (it was stopped)"),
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

Queries and steps are computed by worker processes within a time limit (the server's,
or the request's own `timeout` in seconds, up to the server's maximum): past it, or when
the client disconnects, the computation is stopped (a 504 names the limit) and a stopped
step stores nothing. When the server has a token, every request needs
`Authorization: Bearer <token>`.
"""


class KnowledgeService:
    """The service over one knowledge base: its state (the store, the worker pool, the
    writers' lock, the answer cache) and one method per group of routes.

    Raises
    ------
    KnowledgeBaseError
        If there is no knowledge base at ``path``.
    """

    def __init__(self, path: str | Path, options: ServiceOptions | None = None) -> None:
        self.options = options or ServiceOptions()
        self.kb = KnowledgeBase.open(path, options=self.options.store)
        self.pool = WorkerPool(
            self.kb.path, size=self.options.worker_count, store=self.options.store
        )
        self.writer = asyncio.Lock()  # one step at a time from this server
        self.answers = Answers(self.options.query_cache)

    @asynccontextmanager
    async def lifespan(self, _: FastAPI) -> AsyncIterator[None]:
        """Start the workers before the first request; stop them and close the store."""
        try:
            await self.pool.start()  # before the first request: it does not wait for imports
            try:
                yield
            finally:
                await self.pool.close()
        finally:
            self.kb.close()

    def app(self) -> FastAPI:
        """The FastAPI application with every route, middleware and error handler."""
        app = FastAPI(
            title="mlncla knowledge base",
            version=__version__,
            summary="Cumulative learning (MLN-CLA) and zero-shot queries over one knowledge base",
            description=_DESCRIPTION,
            lifespan=self.lifespan,
            responses=_ERRORS,
        )
        app.state.pool = self.pool  # for monitoring: its workers' ids
        # Outermost last: the Host and token checks come before CORS and before any body.
        app.add_middleware(BodyLimit, limit=self.options.max_body_bytes)
        if self.options.cors_origins:
            app.add_middleware(
                CORSMiddleware,
                allow_origins=list(self.options.cors_origins),
                allow_methods=["GET", "POST"],
                allow_headers=["Authorization", "Content-Type"],
            )
        app.add_middleware(
            Guard, token=self.options.token, allowed_hosts=self.options.allowed_hosts, pages=PAGES
        )
        add_error_handlers(app)
        # the HTML pages at / (not in the OpenAPI schema)
        Dashboard(self.kb, self.pool, self.options).mount(app)
        self.add_step_routes(app)
        self.add_query_routes(app)
        self.add_knowledge_routes(app)
        self.add_history_routes(app)
        return app

    def add_step_routes(self, app: FastAPI) -> None:
        """The writers: ``POST /steps`` and ``POST /undo``."""
        kb, pool, options, writer = self.kb, self.pool, self.options, self.writer

        @app.post(
            "/steps",
            status_code=201,
            openapi_extra=_body(LearnRequest),
            response_model_exclude_unset=True,
        )
        async def learn(http: Request, report: _Detail = "summary") -> StepResponse:
            """One learning step (a transaction): new evidence, new formulas, or both.
            Returns the step's report, with the ``step`` it became and the ``base`` it was
            computed on; ``report=full`` adds every formula's weights and counts before
            and after. A step that runs out of time (``timeout``) or whose client goes
            away is stopped and stores nothing."""
            async with Call(http, "learning step", pool, options) as call:
                request = await call.decode(LearnRequest)
                call.ask_for(request.timeout)
                if request.evidence is None and request.formulas is None:
                    raise ServiceInputError(
                        "a learning step needs evidence, formulas or both",
                        hint='send {"evidence": [...]} and/or {"formulas": "..."}',
                    )
                async with call.holding(writer):
                    data: dict[str, Any] = await call.run(LearnTask(request))
            return StepResponse.model_validate(_report_body(data, full=report == "full"))

        @app.post("/undo", status_code=201, openapi_extra=_body(UndoRequest))
        async def undo(http: Request) -> UndoResponse:
            """Restore the state after step ``to``, as a new step (history is never
            rewritten)."""
            async with Call(http, "undo", pool, options) as call:
                request = await call.decode(UndoRequest)
                async with call.holding(writer):
                    number = await to_thread.run_sync(
                        lambda: kb.undo(request.to, base=request.base)
                    )
            return UndoResponse(step=number, to=request.to)

    def add_query_routes(self, app: FastAPI) -> None:
        """The readers that compute: ``POST /query``."""
        kb, pool, options, answers = self.kb, self.pool, self.options, self.answers

        @app.post("/query", openapi_extra=_body(QueryRequest))
        async def query(http: Request) -> QueryResponse:
            """Marginals of the query predicates given the evidence (exact where
            possible), with how they were computed (``convergence``) and optional
            explanations (which ground formulas pull each atom up or down). A query that
            runs out of time (``timeout``) or whose client goes away is stopped."""
            async with Call(http, "query", pool, options) as call:
                request = await call.decode(QueryRequest)
                call.ask_for(request.timeout)
                step = kb.step
                text = evidence_text(request.evidence, request.evidence_name)
                key = (step, text, request.evidence_name, *_query_key(request))
                task = QueryTask(step, request, options.grounding())
                # Sampling without a seed gives a new answer each time: never kept, never
                # awaited.
                deterministic = request.seed is not None or request.method in ("auto", "exact")
                return await answers.answer(
                    key, call, lambda: call.run(task), deterministic=deterministic
                )

    def add_knowledge_routes(self, app: FastAPI) -> None:
        """What the knowledge base holds: ``/knowledge``, a category's triplets,
        ``/export``."""
        kb = self.kb

        @app.get("/knowledge")
        def knowledge(step: int | None = Query(None, ge=0, le=MAX_INTEGER)) -> KnowledgeSummary:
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
            step: int | None = Query(None, ge=0, le=MAX_INTEGER),
            offset: int = Query(0, ge=0, le=MAX_INTEGER),
            limit: int = Query(100, ge=1, le=10_000),
        ) -> TripletPage:
            """One category's triplets (formula, weight w, evidence count z), a page at a
            time."""
            number, current = kb.snapshot(step)
            if index not in {c.index for c in current.categories}:
                valid = ", ".join(str(c.index) for c in current.categories)
                raise ServiceNotFoundError(
                    f"no knowledge category {index} at step {number}",
                    hint=f"valid categories: {valid}",
                )
            category = current.category(index)
            mln, keys = current.to_mln([index])
            page = slice(offset, offset + limit)
            rows = [
                TripletBody(
                    formula=format_formula(f.formula),
                    weight=category.triplets[key].weight,
                    count=category.triplets[key].count,
                )
                for key, f in zip(keys[page], mln.formulas[page], strict=True)
            ]
            return TripletPage(
                step=number, category=index, total=len(keys), offset=offset, triplets=rows
            )

        @app.get("/export", response_model=None)
        def export(
            format: Literal["mln", "json"] = "mln",
            step: int | None = Query(None, ge=0, le=MAX_INTEGER),
        ) -> PlainTextResponse | dict[str, Any]:
            """The knowledge as an expanded ``.mln`` (as ``mlncla kb export``) or as JSON."""
            _, current = kb.snapshot(step)
            if format == "json":
                return knowledge_to_json(current)
            return PlainTextResponse(format_mln(current.to_mln()[0], expand=True))

    def add_history_routes(self, app: FastAPI) -> None:
        """The steps so far and liveness: ``/history``, ``/health``."""
        kb = self.kb

        @app.get("/health")
        async def health() -> Health:
            """Liveness, the version and the knowledge base's last step (answered on the
            event loop, at once, whatever the workers are computing)."""
            return Health(
                status="ok", version=__version__, knowledge_base=str(kb.path), step=kb.step
            )

        @app.get("/history", response_model_exclude_unset=True)
        def history(
            offset: int = Query(0, ge=0, le=MAX_INTEGER),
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
                        kind=cast(StepKind, e.kind),
                        base=e.base,
                        inputs=e.inputs,
                        report=_entry_report(e, full=report == "full"),
                    )
                    for e in entries
                ],
            )


def create_app(path: str | Path, options: ServiceOptions | None = None) -> FastAPI:
    """The service over the knowledge base at ``path`` (opened now, closed at shutdown).

    Raises
    ------
    KnowledgeBaseError
        If there is no knowledge base at ``path``.
    """
    return KnowledgeService(path, options).app()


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


def _entry_report(entry: HistoryEntry, *, full: bool) -> StepResponse | UndoReport | InitReport:
    """A stored step's report, typed by its kind."""
    if entry.kind == "undo":
        return UndoReport(to=entry.report["to"])
    if entry.kind == "init":
        return InitReport(templates=entry.report.get("templates"))
    body = {**_report_body(entry.report, full=full), "step": entry.number, "base": entry.base}
    return StepResponse.model_validate(body)


def _report_body(report: dict[str, Any], *, full: bool) -> dict[str, Any]:
    """A step's report as the ``/steps`` response: counted by what the strategy kept,
    with every formula's row only if ``full``."""
    body = _summary(report)
    if full and "formulas" in report:
        body["formulas"] = report["formulas"]
    return body


def _query_key(request: QueryRequest) -> tuple[Any, ...]:
    names = None if request.query is None else tuple(request.query)
    worlds = (tuple(request.closed_world or ()), tuple(request.open_world or ()))
    return (names, tuple(request.explain), request.method, request.seed, *worlds)


def _body(model: type[BaseModel]) -> dict[str, Any]:
    """The OpenAPI request body of an endpoint that reads its body itself."""
    schema = {"schema": model.model_json_schema(ref_template="#/components/schemas/{model}")}
    return {"requestBody": {"required": True, "content": {"application/json": schema}}}
