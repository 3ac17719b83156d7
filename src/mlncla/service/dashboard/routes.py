"""The dashboard's routes: HTML pages rendered on the server (jinja2 templates, SVG plots,
no script), their data computed by the service's workers."""

from __future__ import annotations

import functools
import hmac
import math
from collections.abc import Awaitable, Callable
from dataclasses import asdict, dataclass
from typing import Annotated, Any
from urllib.parse import parse_qs, urlencode

from fastapi import FastAPI, Query, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from jinja2 import Environment, PackageLoader, select_autoescape
from pydantic import ValidationError

from mlncla.errors import MlnclaError
from mlncla.service.calls import Call
from mlncla.service.dashboard import views
from mlncla.service.dashboard.svg import PALETTE, Series, bar_chart, line_plot
from mlncla.service.errors import error_body, status_of
from mlncla.service.middleware import Pages
from mlncla.service.options import ServiceOptions
from mlncla.service.pool import WorkerPool, WorkerReplyError
from mlncla.service.schemas import MAX_INTEGER, QueryRequest, QueryResponse
from mlncla.service.worker import QueryTask, ReadTask
from mlncla.store import KnowledgeBase

__all__ = ["PAGES", "Dashboard"]

PAGES = Pages(root="/", prefix="/dashboard/", login="/dashboard/login", cookie="mlncla_token")
_NAV = (
    ("/", "summary"),
    ("/dashboard/timeline", "timeline"),
    ("/dashboard/formulas", "formulas"),
    ("/dashboard/trajectory", "weights over steps"),
    ("/dashboard/query", "query"),
)
_METHODS = ("auto", "exact", "mcsat", "gibbs", "tempering", "map")
_PAGE_ROWS = 100
_MAX_SERIES = 32  # lines in one plot: more is unreadable
_TEMPLATES = Environment(
    loader=PackageLoader("mlncla.service.dashboard", "templates"),
    autoescape=select_autoescape(["html"]),
    trim_blocks=True,
    lstrip_blocks=True,
)


@dataclass(frozen=True)
class _FormulaQuery:
    step: int | None
    text: str
    category: int | None
    sort: str
    order: str
    offset: int

    def link(self, **changes: Any) -> str:
        values = {**asdict(self), **changes}
        shown = {
            k: v for k, v in values.items() if v is not None and v != "" and (k, v) != ("offset", 0)
        }
        return "/dashboard/formulas?" + urlencode(shown)


class Dashboard:
    """The pages over one service's knowledge base ``kb`` (the server's connection, for
    the last step's number), computed by ``pool``'s workers."""

    def __init__(self, kb: KnowledgeBase, pool: WorkerPool, options: ServiceOptions) -> None:
        self.kb = kb
        self.kb_name = kb.path.name
        self.pool = pool
        self.options = options
        self.query = kb.config.query

    def mount(self, app: FastAPI) -> None:
        """Add the pages to ``app`` (outside its OpenAPI schema: they are not the API)."""
        routes: list[tuple[str, str, Callable[..., Any]]] = [
            ("GET", "/", self.summary),
            ("GET", "/dashboard/timeline", self.timeline),
            ("GET", "/dashboard/formulas", self.formulas),
            ("GET", "/dashboard/trajectory", self.trajectory),
            ("GET", "/dashboard/query", self.query_form),
            ("POST", "/dashboard/query", self.query_answer),
            ("GET", PAGES.login, self.login_form),
            ("POST", PAGES.login, self.login),
        ]
        for method, path, endpoint in routes:
            app.add_api_route(
                path,
                self._shown(endpoint),
                methods=[method],
                include_in_schema=False,
                response_class=HTMLResponse,
                response_model=None,
            )

    # -- helpers -------------------------------------------------------------------------
    def _shown(self, endpoint: Callable[..., Awaitable[Response]]) -> Callable[..., Any]:
        """``endpoint``, its errors shown as a page (the API's answer is a JSON body)."""

        @functools.wraps(endpoint)
        async def page(*args: Any, **kwargs: Any) -> Response:
            try:
                return await endpoint(*args, **kwargs)
            except WorkerReplyError as error:
                text, status = str(error.body["text"]), error.status
            except MlnclaError as error:
                text, status = error_body(error)["text"], status_of(error)
            return self._page("error.html", "", "Error", status=status, error=text)

        return page

    def _page(
        self, template: str, here: str, title: str, status: int = 200, **data: Any
    ) -> HTMLResponse:
        html = _TEMPLATES.get_template(template).render(
            title=title, nav=_NAV, here=here, kb_name=self.kb_name, inf=math.inf, **data
        )
        return HTMLResponse(html, status_code=status)

    async def _read(self, http: Request, function: Callable[..., Any], *arguments: Any) -> Any:
        async with Call(http, "dashboard page", self.pool, self.options) as call:
            return await call.run(ReadTask(function, arguments))

    # -- pages ---------------------------------------------------------------------------
    async def summary(self, http: Request) -> HTMLResponse:
        """``GET /``: the knowledge base's summary page (its last step)."""
        summary = await self._read(http, views.knowledge_summary)
        return self._page("summary.html", "/", "Knowledge base", s=summary)

    async def timeline(self, http: Request) -> HTMLResponse:
        """``GET /dashboard/timeline``: every step, oldest first, with what it brought and changed
        and the undo steps that took it back."""
        entries = await self._read(http, views.timeline)
        return self._page("timeline.html", "/dashboard/timeline", "Timeline", entries=entries)

    async def formulas(
        self,
        http: Request,
        text: str = Query("", max_length=1000),
        category: str = Query("", max_length=20),
        sort: str = Query("formula", pattern="^(formula|category|weight|count)$"),
        order: str = Query("asc", pattern="^(asc|desc)$"),
        offset: int = Query(0, ge=0, le=MAX_INTEGER),
        step: int | None = Query(None, ge=0, le=MAX_INTEGER),
    ) -> HTMLResponse:
        """``GET /dashboard/formulas``: one page of a step's formulas with their weights and
        evidence counts, filtered by ``text`` and ``category`` and sorted by ``sort`` (``order``:
        ``asc`` or ``desc``), starting at row ``offset``."""
        # An empty <select> value is "all categories", so the category comes as text.
        chosen = int(category) if category.strip().isdigit() else None
        q = _FormulaQuery(step, text, chosen, sort, order, offset)
        page: views.FormulaPage = await self._read(
            http,
            views.formula_page,
            {
                "step": step,
                "text": text,
                "category": chosen,
                "sort": sort,
                "descending": order == "desc",
                "offset": offset,
                "limit": _PAGE_ROWS,
            },
        )
        columns = ("formula", "category", "weight", "count")
        sort_links = {
            c: q.link(sort=c, order="desc" if q.sort == c and q.order == "asc" else "asc", offset=0)
            for c in columns
        }
        previous = q.link(offset=max(0, offset - _PAGE_ROWS)) if offset > 0 else None
        following = (
            q.link(offset=offset + _PAGE_ROWS) if offset + _PAGE_ROWS < page.matching else None
        )
        return self._page(
            "formulas.html",
            "/dashboard/formulas",
            "Categories and formulas",
            page=page,
            q=q,
            columns=columns,
            sort_links=sort_links,
            previous=previous,
            next=following,
        )

    async def trajectory(
        self,
        http: Request,
        formula: Annotated[list[str] | None, Query(max_length=_MAX_SERIES)] = None,
        formulas: str = Query("", max_length=20_000),
    ) -> HTMLResponse:
        """``GET /dashboard/trajectory``: the weights of the chosen formulas (``formula`` parameters
        and the lines of ``formulas``) over the steps, as an SVG plot with the undo steps marked."""
        typed = [line.strip() for line in formulas.splitlines() if line.strip()]
        chosen = [*(formula or ()), *typed]
        chosen = list(dict.fromkeys(chosen))
        found = views.Trajectories(0, {}, {})
        if chosen:
            found = await self._read(http, views.trajectories, chosen)
        series = [Series(label, tuple(v)) for label, v in found.series.items()]
        marks = {step: f"undo to {to}" for step, to in found.undos.items()}
        return self._page(
            "trajectory.html",
            "/dashboard/trajectory",
            "Weights over the steps",
            series=series,
            last=found.last,
            svg=line_plot(series, marks=marks) if series else "",
            colours=[PALETTE[k % len(PALETTE)] for k in range(len(series))],
            typed="\n".join(chosen),
        )

    async def query_form(self, _: Request) -> HTMLResponse:
        """``GET /dashboard/query``: the empty query form."""
        form = {"evidence": "", "query": "", "method": "auto", "explain": ""}
        return self._query_page(form)

    async def query_answer(self, http: Request) -> HTMLResponse:
        """``POST /dashboard/query``: the form's query answered on the last step: the marginals as
        bars, and the explanation of the atom asked for; an invalid form or a failed query is
        shown on the form with its message."""
        fields = await _form(http)
        form = {
            "evidence": fields.get("evidence", ""),
            "query": fields.get("query", ""),
            "method": fields.get("method", "auto"),
            "explain": fields.get("explain", "").strip(),
        }
        try:
            request = QueryRequest.model_validate(
                {
                    "evidence": form["evidence"],
                    "query": form["query"].replace(",", " ").split() or None,
                    "explain": [form["explain"]] if form["explain"] else [],
                    "method": form["method"],
                }
            )
        except ValidationError as error:
            problems = "; ".join(str(e["msg"]) for e in error.errors()[:3])
            return self._query_page(form, error=f"the form is not valid: {problems}", status=422)
        try:
            async with Call(http, "query", self.pool, self.options) as call:
                answer: QueryResponse = await call.run(
                    QueryTask(self.kb.step, request, self.options.grounding())
                )
        except WorkerReplyError as error:
            return self._query_page(form, error=error.body["text"], status=error.status)
        except MlnclaError as error:
            return self._query_page(form, error=error_body(error)["text"], status=400)
        return self._query_page(form, answer=answer)

    def _query_page(
        self,
        form: dict[str, str],
        *,
        answer: QueryResponse | None = None,
        error: str | None = None,
        status: int = 200,
    ) -> HTMLResponse:
        marginals = sorted(answer.marginals.items()) if answer else []
        return self._page(
            "query.html",
            "/dashboard/query",
            "Query",
            status=status,
            form=form,
            methods=_METHODS,
            default_query=self.query,
            answer=answer,
            error=error,
            marginals=marginals,
            atoms=[atom for atom, _ in marginals],
            bars=bar_chart(marginals) if marginals else "",
            explanation=answer.explanations[0] if answer and answer.explanations else None,
        )

    # -- login ---------------------------------------------------------------------------
    async def login_form(self, _: Request) -> Response:
        """``GET /dashboard/login``: the token form (a redirect to ``/`` when the service has no
        token)."""
        if self.options.token is None:
            return RedirectResponse("/", status_code=303)
        return self._page("login.html", PAGES.login, "Log in", error=None)

    async def login(self, http: Request) -> Response:
        """``POST /dashboard/login``: a correct token is set as a cookie and redirects to ``/``; a
        wrong one shows the form again with status 401."""
        token = self.options.token
        if token is None:
            return RedirectResponse("/", status_code=303)
        given = (await _form(http)).get("token", "").strip()
        if not hmac.compare_digest(given.encode(), token.encode()):
            return self._page(
                "login.html",
                PAGES.login,
                "Log in",
                status=401,
                error="that is not the token this service was started with",
            )
        response = RedirectResponse("/", status_code=303)
        response.set_cookie(PAGES.cookie, token, httponly=True, samesite="strict", path="/")
        return response


async def _form(http: Request) -> dict[str, str]:
    """The fields of a form POST (``application/x-www-form-urlencoded``), the last value
    of each."""
    body = await http.body()
    parsed = parse_qs(body.decode("utf-8", "replace"), keep_blank_values=True)
    return {name: values[-1] for name, values in parsed.items()}
