"""Running the service: in the foreground (``mlncla serve``) or in a background thread
(tests, benchmarks, or a program embedding it)."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable
from pathlib import Path
from types import TracebackType

import uvicorn

from mlncla.errors import MlnclaError
from mlncla.service.app import ServiceOptions, create_app

__all__ = ["ServerThread", "ServiceStartError", "serve"]

LOOPBACK = "127.0.0.1"


class ServiceStartError(MlnclaError, OSError):
    """The service cannot listen on the address (in use, not allowed) or did not start."""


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


def _url(sock: socket.socket) -> str:
    host, port = sock.getsockname()[:2]
    shown = f"[{host}]" if ":" in host else host
    return f"http://{shown}:{port}"


def serve(
    path: str | Path,
    *,
    host: str = LOOPBACK,
    port: int = 8000,
    options: ServiceOptions | None = None,
    log_level: str = "info",
    on_listen: Callable[[str], None] | None = None,
) -> None:
    """Serve the knowledge base at ``path`` until interrupted (Ctrl-C, SIGTERM);
    ``on_listen`` is called with the service's URL once the socket is bound (``port=0``
    binds a free port).

    Raises
    ------
    KnowledgeBaseError
        No knowledge base at ``path``.
    ServiceStartError
        The address cannot be used.
    """
    app = create_app(path, options)
    sock = _listen(host, port)
    if on_listen is not None:
        on_listen(_url(sock))
    server = uvicorn.Server(uvicorn.Config(app, log_level=log_level, lifespan="on"))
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
        startup_timeout: float = 20.0,
    ) -> None:
        self._app = create_app(path, options)
        self._host = host
        self._port = port
        self._timeout = startup_timeout
        self._server: uvicorn.Server | None = None
        self._thread: threading.Thread | None = None
        self._socket: socket.socket | None = None
        self.url = ""

    def __enter__(self) -> ServerThread:
        self._socket = _listen(self._host, self._port)
        config = uvicorn.Config(self._app, log_level="warning", lifespan="on")
        self._server = uvicorn.Server(config)
        self._thread = threading.Thread(
            target=self._server.run, kwargs={"sockets": [self._socket]}, daemon=True
        )
        self._thread.start()
        deadline = time.monotonic() + self._timeout
        while not self._server.started:
            if not self._thread.is_alive() or time.monotonic() > deadline:
                self.__exit__(None, None, None)
                raise ServiceStartError(
                    f"the service on {_url(self._socket)} did not start within {self._timeout:g} s",
                    hint="see the log above for the reason",
                )
            time.sleep(0.01)
        self.url = _url(self._socket)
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
