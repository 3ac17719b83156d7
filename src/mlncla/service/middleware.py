"""ASGI middleware that acts before a request body is read: the ``Host`` allow-list, the
bearer token and the body size limit.

A web page the operator opens can make the browser send requests to ``127.0.0.1`` under
a name the attacker controls (DNS rebinding); the browser then sends that name as
``Host``. Answering only to loopback names and configured ones blocks it. The token
comparison takes the same time whatever the token (:func:`hmac.compare_digest`).
"""

from __future__ import annotations

import hmac
from collections.abc import Awaitable, Callable, Iterable, MutableMapping
from dataclasses import dataclass
from http.cookies import CookieError, SimpleCookie
from typing import Any

from fastapi import HTTPException
from starlette.responses import JSONResponse, RedirectResponse

from mlncla.errors import MlnclaError
from mlncla.service.errors import AuthenticationError, HostNotAllowedError, error_body

__all__ = ["LOOPBACK_HOSTS", "BodyLimit", "Guard", "Pages", "RequestTooLargeError", "host_name"]

LOOPBACK_HOSTS = ("localhost", "127.0.0.1", "[::1]")

Scope = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[MutableMapping[str, Any]]]
Send = Callable[[MutableMapping[str, Any]], Awaitable[None]]


class RequestTooLargeError(MlnclaError, ValueError):
    """A request body is larger than ``ServiceOptions.max_body_bytes``."""


def host_name(value: str) -> str:
    """A ``Host`` header (or a configured name) without its port, in lower case; IPv6
    addresses in brackets.

    >>> host_name("LocalHost:8000"), host_name("[::1]:80"), host_name("::1")
    ('localhost', '[::1]', '[::1]')
    """
    value = value.strip().lower()
    if value.startswith("["):
        end = value.find("]")
        return value[: end + 1] if end > 0 else value
    if value.count(":") > 1:  # a bare IPv6 address (only in configuration)
        return f"[{value}]"
    name, colon, port = value.partition(":")
    if colon and not port.isdigit():
        return value  # not host:port; matches no allowed name
    return name.removesuffix(".")  # "localhost." is "localhost"


@dataclass(frozen=True)
class Pages:
    """The paths of browser pages (the dashboard). A browser cannot add a header to a
    link it follows, so on these paths the token may also come from the cookie
    ``cookie`` (set by the login form, ``SameSite=Strict``: another site's page cannot
    make the browser send it), and a request without it is sent to ``login``, which
    needs no token. The API's paths take the header only."""

    root: str
    prefix: str
    login: str
    cookie: str

    def __contains__(self, path: object) -> bool:
        return path == self.root or (isinstance(path, str) and path.startswith(self.prefix))


class Guard:
    """Refuse a request whose ``Host`` is not allowed (400), then, when the service has
    a token, one without ``Authorization: Bearer <token>`` (401), or on a page of
    ``pages`` without the token's cookie either (a redirection to the login form)."""

    def __init__(
        self,
        app: Any,
        *,
        token: str | None,
        allowed_hosts: Iterable[str],
        pages: Pages | None = None,
    ) -> None:
        self.app = app
        self.token = None if token is None else token.encode()
        self.hosts = frozenset(host_name(h) for h in (*LOOPBACK_HOSTS, *allowed_hosts))
        self.pages = pages

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "lifespan":
            await self.app(scope, receive, send)
            return
        if scope["type"] != "http":  # the service has no websockets
            await send({"type": "websocket.close", "code": 1008})
            return
        headers = dict(scope["headers"])
        refusal: JSONResponse | RedirectResponse | None = self._host_refusal(headers.get(b"host"))
        path = str(scope.get("path", ""))
        if refusal is None and self.pages is not None and path in self.pages:
            refusal = self._page_refusal(path, headers)
        elif refusal is None:
            refusal = self._token_refusal(headers.get(b"authorization"))
        if refusal is None:
            await self.app(scope, receive, send)
        else:
            await refusal(scope, receive, send)

    def _host_refusal(self, header: bytes | None) -> JSONResponse | None:
        if header is not None and host_name(header.decode("latin-1")) in self.hosts:
            return None
        shown = "no Host header" if header is None else f"Host {header.decode('latin-1')!r}"
        error = HostNotAllowedError(
            f"this service does not answer to {shown}",
            hint="use a loopback name (localhost, 127.0.0.1, [::1]) or a name the server "
            "allows (mlncla serve --allowed-host NAME); other names are refused because a "
            "web page could use them to reach the service (DNS rebinding)",
        )
        return JSONResponse(error_body(error), status_code=400)

    def _page_refusal(
        self, path: str, headers: dict[bytes, bytes]
    ) -> JSONResponse | RedirectResponse | None:
        assert self.pages is not None
        if self.token is None or path == self.pages.login:
            return None
        if self._token_refusal(headers.get(b"authorization")) is None:
            return None
        cookie = _cookie(headers.get(b"cookie"), self.pages.cookie)
        if cookie is not None and hmac.compare_digest(cookie.encode(), self.token):
            return None
        return RedirectResponse(self.pages.login, status_code=303)

    def _token_refusal(self, header: bytes | None) -> JSONResponse | None:
        if self.token is None:
            return None
        scheme, _, credential = (header or b"").partition(b" ")
        if scheme.lower() == b"bearer" and hmac.compare_digest(credential.strip(), self.token):
            return None
        if header is None or scheme.lower() != b"bearer":
            message = "this service needs a bearer token: send 'Authorization: Bearer <token>'"
            challenge = "Bearer"
        else:
            message = "the bearer token is not the one this service was started with"
            challenge = 'Bearer error="invalid_token"'
        error = AuthenticationError(
            message,
            hint="the token is in the file given to mlncla serve --token-file, or in the "
            "server's MLNCLA_TOKEN environment variable",
        )
        return JSONResponse(
            error_body(error), status_code=401, headers={"WWW-Authenticate": challenge}
        )


def _cookie(header: bytes | None, name: str) -> str | None:
    """The value of cookie ``name`` in a ``Cookie`` header (``None``: absent, malformed).

    >>> _cookie(b"a=1; mlncla_token=abc", "mlncla_token"), _cookie(None, "a")
    ('abc', None)
    """
    if header is None:
        return None
    cookies: SimpleCookie = SimpleCookie()
    try:
        cookies.load(header.decode("latin-1"))
    except CookieError:
        return None
    morsel = cookies.get(name)
    return None if morsel is None else morsel.value


class BodyLimit:
    """Refuse bodies above the limit, by header or while they stream in (413)."""

    def __init__(self, app: Any, limit: int) -> None:
        self.app = app
        self.limit = limit

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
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
