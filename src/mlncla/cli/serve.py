"""``mlncla serve KB``: the knowledge base as an HTTP JSON service (needs the ``serve``
extra; FastAPI and uvicorn are imported only when this command runs)."""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
from pathlib import Path
from typing import Any

from mlncla.cli.commands import HELP
from mlncla.cli.extras import require
from mlncla.cli.options import add_option
from mlncla.errors import MlnclaError

__all__ = ["register"]


def register(commands: Any) -> None:
    """Add ``mlncla serve`` to ``commands`` (argparse's sub-parsers), its handler as the ``run``
    default."""
    # The defaults are ServiceOptions' own: reading them needs the service extra.
    require("fastapi", "uvicorn", "pydantic", extra="serve", command="mlncla serve")
    from mlncla.service import ServiceOptions
    from mlncla.store import StoreOptions

    serve = commands.add_parser(
        "serve",
        help=HELP["serve"],
        description="An HTTP JSON API over one knowledge base: learn a step, query, "
        "knowledge, history, undo, export, health. Writers go one at a time, readers see a "
        "consistent snapshot. Binds to loopback unless --host says otherwise (then a token "
        "is required). Queries and steps run in worker processes, each within a time limit.",
    )
    serve.add_argument("kb", type=Path, metavar="KB", help="the knowledge base to serve")
    serve.add_argument("--host", default="127.0.0.1", help="address to bind (default loopback)")
    serve.add_argument("--port", type=int, default=8000, help="port (default 8000; 0: any free)")
    for flags, owner, name, kind, metavar, text in (
        (("--max-body",), ServiceOptions, "max_body_bytes", int, "BYTES",
         "largest request body accepted (default %(default)s)"),
        (("--retries",), StoreOptions, "retries", int, "N",
         "recompute a step overtaken by another writer up to N times (default %(default)s)"),
        (("--query-cache",), ServiceOptions, "query_cache", int, "N",
         "remember N exact answers per step (the same question is computed once; 0: off; "
         "default %(default)s)"),
        (("--workers",), ServiceOptions, "workers", int, "N",
         "worker processes computing queries and steps (default: one per core)"),
        (("--query-timeout",), ServiceOptions, "query_timeout", float, "SECONDS",
         "time limit of a query (default %(default)s; a request may ask for its own "
         "'timeout')"),
        (("--step-timeout",), ServiceOptions, "step_timeout", float, "SECONDS",
         "time limit of a learning step (default %(default)s)"),
        (("--max-timeout",), ServiceOptions, "max_timeout", float, "SECONDS",
         "the largest 'timeout' a request may ask for (default %(default)s)"),
        (("--max-ground-literals",), ServiceOptions, "max_ground_literals", int, "N",
         "grounding budget of one query (default %(default)s, as 'mlncla infer')"),
        (("--max-ground-atoms",), ServiceOptions, "max_ground_atoms", int, "N",
         "largest table of ground atoms of one query (default %(default)s, as 'mlncla "
         "infer')"),
        (("--shutdown-timeout",), ServiceOptions, "shutdown_timeout", float, "SECONDS",
         "on Ctrl-C or SIGTERM, wait this long for requests in flight, then stop them "
         "(default %(default)s; a stopped step stores nothing)"),
    ):  # fmt: skip
        add_option(serve, *flags, owner=owner, name=name, type=kind, metavar=metavar, help=text)
    serve.add_argument(
        "--token-file",
        type=Path,
        metavar="FILE",
        help="require 'Authorization: Bearer <token>' on every request, the token being "
        "this file's content (default: the MLNCLA_TOKEN environment variable, if set)",
    )
    serve.add_argument(
        "--allowed-host",
        action="append",
        default=[],
        metavar="NAME",
        help="a Host name to answer to besides localhost, 127.0.0.1 and [::1] (repeatable)",
    )
    serve.add_argument(
        "--cors-origin",
        action="append",
        default=[],
        metavar="ORIGIN",
        help="an origin browsers may call the service from, e.g. https://robot.example "
        "(repeatable; default: none)",
    )
    serve.add_argument("--ssl-certfile", type=Path, metavar="FILE", help="serve HTTPS")
    serve.add_argument(
        "--ssl-keyfile", type=Path, metavar="FILE", help="the certificate's private key"
    )
    serve.add_argument(
        "--log-level",
        default="info",
        choices=("critical", "error", "warning", "info", "debug"),
        help="what the server logs (default %(default)s)",
    )
    serve.set_defaults(run=_serve)


def _serve(args: argparse.Namespace) -> int:
    require("fastapi", "uvicorn", "pydantic", extra="serve", command="mlncla serve")
    _start_forkserver()
    from mlncla.service import ServiceOptions, serve
    from mlncla.service.server import TLS
    from mlncla.store import StoreOptions

    options = ServiceOptions(
        max_body_bytes=args.max_body,
        query_cache=args.query_cache,
        workers=args.workers,
        query_timeout=args.query_timeout,
        step_timeout=args.step_timeout,
        max_timeout=args.max_timeout,
        shutdown_timeout=args.shutdown_timeout,
        token=_token(args.token_file),
        allowed_hosts=tuple(args.allowed_host),
        cors_origins=tuple(args.cors_origin),
        store=StoreOptions(retries=args.retries),
        max_ground_literals=args.max_ground_literals,
        max_ground_atoms=args.max_ground_atoms,
    )
    tls = None
    if args.ssl_certfile is not None:
        tls = TLS(args.ssl_certfile, args.ssl_keyfile)
    elif args.ssl_keyfile is not None:
        raise MlnclaError("--ssl-keyfile needs --ssl-certfile", hint="give both, or neither")

    def listening(url: str) -> None:
        print(
            f"serving {args.kb} on {url} (dashboard at {url}/, API docs at {url}/docs)",
            file=sys.stderr,
            flush=True,
        )

    # Ctrl-C and SIGTERM are how a service is stopped: uvicorn shuts down gracefully (the
    # knowledge base is closed), then re-raises the signal, which ends here, not in a crash.
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        with contextlib.suppress(KeyboardInterrupt):
            serve(
                args.kb,
                host=args.host,
                port=args.port,
                options=options,
                tls=tls,
                log_level=args.log_level,
                on_listen=listening,
            )
    finally:
        signal.signal(signal.SIGTERM, previous)
    print(f"stopped serving {args.kb}", file=sys.stderr)
    return 0


def _interrupt(number: int, frame: object) -> None:
    raise KeyboardInterrupt


def _start_forkserver() -> None:
    """Start the process the workers are forked from now, so that it imports mlncla
    while this process does (the pool would start it after this process's imports)."""
    import multiprocessing

    if "forkserver" not in multiprocessing.get_all_start_methods():
        return
    from multiprocessing import forkserver

    forkserver.set_forkserver_preload(["mlncla.service.worker"])  # as the pool's
    forkserver.ensure_running()


def _token(path: Path | None) -> str | None:
    """The token from ``path`` (surrounding whitespace removed), else ``MLNCLA_TOKEN``."""
    if path is None:
        return os.environ.get("MLNCLA_TOKEN") or None
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise MlnclaError(
            f"cannot read the token file {path}: {getattr(error, 'strerror', None) or error}",
            hint="give a readable file holding the token (--token-file FILE)",
        ) from None
    return text.strip()
