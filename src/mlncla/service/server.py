"""Running the service: in the foreground (``mlncla serve``) or in a background thread
(tests, benchmarks, or a program embedding it)."""

from __future__ import annotations

import gc
import ipaddress
import socket
import ssl
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from types import TracebackType
from typing import Any

import uvicorn

from mlncla.errors import MlnclaError
from mlncla.service.app import ServiceOptions, create_app

__all__ = ["TLS", "ServerThread", "ServiceStartError", "check_exposure", "is_loopback", "serve"]

LOOPBACK = "127.0.0.1"


class ServiceStartError(MlnclaError, OSError):
    """The service cannot listen on the address (in use, not allowed) or did not start."""


@dataclass(frozen=True)
class TLS:
    """A certificate chain and its private key (PEM files), for HTTPS."""

    certfile: Path
    keyfile: Path | None = None  # None: the key is in the certificate file

    def check(self) -> None:
        """Load the pair once, so that a bad file is an error before the server starts.

        Raises
        ------
        ServiceStartError
            A file is missing or unreadable, or the key does not match the certificate.
        """
        context = ssl.create_default_context(ssl.Purpose.CLIENT_AUTH)
        try:
            context.load_cert_chain(self.certfile, self.keyfile)
        except (OSError, ssl.SSLError) as error:
            files = str(self.certfile) + ("" if self.keyfile is None else f" and {self.keyfile}")
            raise ServiceStartError(
                f"cannot use {files} for TLS: {getattr(error, 'strerror', None) or error}",
                hint="give a PEM certificate (--ssl-certfile) and its private key (--ssl-keyfile)",
            ) from None

    def config(self) -> dict[str, Any]:
        """The pair as uvicorn's ``ssl_certfile`` and ``ssl_keyfile`` settings."""
        return {
            "ssl_certfile": str(self.certfile),
            "ssl_keyfile": self.keyfile and str(self.keyfile),
        }


def is_loopback(host: str) -> bool:
    """Whether ``host`` is a loopback name or address.

    >>> is_loopback("localhost"), is_loopback("::1"), is_loopback("0.0.0.0")
    (True, True, False)
    """
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_exposure(host: str, options: ServiceOptions) -> ServiceOptions:
    """The options for serving on ``host``: on a non-loopback address, a token is
    required, and the address itself (unless a wildcard) joins the allowed Host names.

    Raises
    ------
    ServiceStartError
        A non-loopback ``host`` without a token.
    """
    if is_loopback(host):
        return options
    if options.token is None:
        raise ServiceStartError(
            f"refusing to serve on {host} without a token: anyone who can reach this "
            "address could read and change the knowledge base",
            hint="give a token with --token-file FILE or the MLNCLA_TOKEN environment "
            "variable (clients send 'Authorization: Bearer <token>'), or serve on 127.0.0.1",
        )
    wildcard = host in ("", "0.0.0.0", "::")
    if wildcard or host in options.allowed_hosts:
        return options
    return replace(options, allowed_hosts=(*options.allowed_hosts, host))


def _listen(host: str, port: int) -> socket.socket:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    # IPPROTO_TCP spelt out: asyncio sets TCP_NODELAY only on sockets that say so, and
    # without it every response waits ~40 ms for the client's delayed ACK.
    sock = socket.socket(family, socket.SOCK_STREAM, socket.IPPROTO_TCP)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as error:
        sock.close()
        raise ServiceStartError(
            f"cannot listen on {host}:{port}: {error.strerror or error}",
            hint="choose another --port (0 picks a free one), or stop what is using it",
        ) from None
    sock.listen(2048)
    return sock


def _url(sock: socket.socket, tls: TLS | None = None) -> str:
    host, port = sock.getsockname()[:2]
    shown = f"[{host}]" if ":" in host else host
    return f"{'http' if tls is None else 'https'}://{shown}:{port}"


def _config(app: Any, options: ServiceOptions, tls: TLS | None, log_level: str) -> uvicorn.Config:
    return uvicorn.Config(
        app,
        log_level=log_level,
        lifespan="on",
        # A stop waits this long for requests in flight, then cancels them (their
        # workers are killed): a heavy query does not keep the server alive.
        timeout_graceful_shutdown=int(options.shutdown_timeout + 0.999),
        **({} if tls is None else tls.config()),
    )


def serve(
    path: str | Path,
    *,
    host: str = LOOPBACK,
    port: int = 8000,
    options: ServiceOptions | None = None,
    tls: TLS | None = None,
    log_level: str = "info",
    on_listen: Callable[[str], None] | None = None,
) -> None:
    """Serve the knowledge base at ``path`` until interrupted (Ctrl-C, SIGTERM);
    ``on_listen`` is called with the service's URL once the socket is bound (``port=0``
    binds a free port). ``tls``: serve HTTPS.

    Raises
    ------
    KnowledgeBaseError
        No knowledge base at ``path``.
    ServiceStartError
        The address cannot be used, a non-loopback address without a token, or bad TLS
        files.
    """
    options = check_exposure(host, options or ServiceOptions())
    if tls is not None:
        tls.check()
    app = create_app(path, options)
    sock = _listen(host, port)
    if on_listen is not None:
        on_listen(_url(sock, tls))
    server = uvicorn.Server(_config(app, options, tls, log_level))
    # This process is the server from now on: what it has made (about 96,000 objects,
    # a full collection of them 0.04 s on the event loop) is left out of the collector's
    # full runs, as in the workers (service/worker.py)
    gc.collect()
    gc.freeze()
    try:
        server.run(sockets=[sock])
    finally:
        sock.close()


class ServerThread:
    """The service in a daemon thread on ``host:port`` (port 0: a free one), as a context
    manager; ``url`` is its address once entered. Leaving stops it and waits for it.

    >>> import tempfile, urllib.request, json
    >>> from mlncla.store import KnowledgeBase
    >>> from mlncla.syntax import parse_mln
    >>> path = tempfile.mkdtemp() + "/robot.kb"
    >>> KnowledgeBase.create(path, parse_mln("Shape(object, shape)\\nShape(o, +s)")).close()
    >>> with ServerThread(path) as server:
    ...     json.load(urllib.request.urlopen(server.url + "/health"))["step"]
    0
    """

    def __init__(
        self,
        path: str | Path,
        *,
        host: str = LOOPBACK,
        port: int = 0,
        options: ServiceOptions | None = None,
        tls: TLS | None = None,
        startup_timeout: float = 60.0,
    ) -> None:
        self._options = check_exposure(host, options or ServiceOptions())
        if tls is not None:
            tls.check()
        self._tls = tls
        self.app = create_app(path, self._options)
        self._host = host
        self._port = port
        self._timeout = startup_timeout
        self._server: uvicorn.Server | None = None
        self._thread: threading.Thread | None = None
        self._socket: socket.socket | None = None
        self.url = ""

    def __enter__(self) -> ServerThread:
        self._socket = _listen(self._host, self._port)
        self._server = uvicorn.Server(_config(self.app, self._options, self._tls, "warning"))
        self._thread = threading.Thread(
            target=self._server.run, kwargs={"sockets": [self._socket]}, daemon=True
        )
        self._thread.start()
        deadline = time.monotonic() + self._timeout
        while not self._server.started:
            if not self._thread.is_alive() or time.monotonic() > deadline:
                self.__exit__(None, None, None)
                raise ServiceStartError(
                    f"the service on {_url(self._socket, self._tls)} did not start within "
                    f"{self._timeout:g} s",
                    hint="see the log above for the reason",
                )
            time.sleep(0.01)
        self.url = _url(self._socket, self._tls)
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        if self._server is not None:
            self._server.should_exit = True
        if self._thread is not None:
            self._thread.join(timeout=30)
        if self._socket is not None:
            self._socket.close()
