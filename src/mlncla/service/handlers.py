"""The service's error handlers: every error a JSON :class:`ErrorBody`, never a traceback."""

from __future__ import annotations

import logging

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from starlette.exceptions import HTTPException as StarletteHTTPException

from mlncla.errors import MlnclaError
from mlncla.service.decode import suggestion
from mlncla.service.errors import error_body, status_of
from mlncla.service.inputs import ServiceInputError
from mlncla.service.pool import ClientGoneError, WorkerInternalError, WorkerReplyError

__all__ = ["add_error_handlers"]

log = logging.getLogger("mlncla.service.app")  # (where these messages were always logged)


def add_error_handlers(app: FastAPI) -> None:
    """Every error as a JSON :class:`ErrorBody` (the CLI's message), never a traceback."""

    @app.exception_handler(MlnclaError)
    async def mlncla_error(_: Request, error: MlnclaError) -> JSONResponse:
        return JSONResponse(error_body(error), status_code=status_of(error))

    @app.exception_handler(WorkerReplyError)
    async def worker_error(_: Request, error: WorkerReplyError) -> JSONResponse:
        return JSONResponse(error.body, status_code=error.status)

    @app.exception_handler(ClientGoneError)
    async def client_gone(request: Request, _: ClientGoneError) -> Response:
        log.info("%s %s cancelled: the client went away", request.method, request.url.path)
        return Response(status_code=499)  # no one reads it

    @app.exception_handler(StarletteHTTPException)
    async def http_error(_: Request, error: StarletteHTTPException) -> JSONResponse:
        if isinstance(error.detail, dict):
            return JSONResponse(error.detail, status_code=error.status_code)
        body = error_body(MlnclaError(str(error.detail)))
        body["error"] = "HTTPError"
        return JSONResponse(body, status_code=error.status_code, headers=error.headers)

    @app.exception_handler(WorkerInternalError)
    @app.exception_handler(Exception)
    async def internal_error(_: Request, error: Exception) -> JSONResponse:
        if isinstance(error, WorkerInternalError):
            description = str(error)  # the worker's traceback is logged already
        else:
            log.error("internal error", exc_info=error)
            description = f"{type(error).__name__}: {error}"
        body = error_body(
            MlnclaError(
                f"internal error: {description}",
                hint="this is a bug in mlncla, not in the request; the server log has the "
                "traceback (please report it). A step is stored whole or not at all: "
                "GET /history shows whether it was",
            )
        )
        body["error"] = "InternalError"
        return JSONResponse(body, status_code=500)

    @app.exception_handler(RequestValidationError)
    async def validation_error(_: Request, error: RequestValidationError) -> JSONResponse:
        errors = error.errors()[:5]
        problems = [f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in errors]
        hints = [h for e in errors if (h := suggestion(e)) is not None]
        body = error_body(
            ServiceInputError(
                "the request does not match the schema: " + "; ".join(problems),
                hint="; ".join([*hints, "see the request schemas at /docs"]),
            )
        )
        return JSONResponse(body, status_code=422)
