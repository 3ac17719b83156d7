"""The service's options: one frozen, validated object (``mlncla serve`` builds it)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

from mlncla.grounding import GroundingOptions
from mlncla.options import Each, Integer, OptionError, Real, Rule, sequence, validate
from mlncla.store import StoreOptions

__all__ = ["MIN_TOKEN_LENGTH", "ServiceOptions", "default_workers"]

MIN_TOKEN_LENGTH = 16  # characters: a guessable token is no protection


def default_workers() -> int:
    """The cores this process may use (the affinity mask where the system has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on every system
        return os.cpu_count() or 1


class _Token(Rule):
    def allows(self, value: Any) -> bool:
        return value is None or (
            isinstance(value, str)
            and len(value) >= MIN_TOKEN_LENGTH
            and value.isascii()
            and value.isprintable()
            and not any(c.isspace() for c in value)
        )

    def describe(self) -> str:
        return f"None or at least {MIN_TOKEN_LENGTH} printable ASCII characters without spaces"

    def hint(self, value: Any) -> str | None:
        return 'make one with: python -c "import secrets; print(secrets.token_urlsafe(32))"'


class _Name(Rule):
    def allows(self, value: Any) -> bool:
        return isinstance(value, str) and bool(value) and value.isprintable() and " " not in value

    def describe(self) -> str:
        return "a non-empty name without spaces"


@dataclass(frozen=True, kw_only=True)
class ServiceOptions:
    """How the service runs.

    max_body_bytes
        The largest request body accepted (413 above it, before anything is parsed).
    query_cache
        How many deterministic query answers are remembered (per step; 0 disables).
    workers
        Worker processes that compute queries and learning steps (``None``: one per core
        this process may use). Each holds its own connection to the knowledge base.
    query_timeout, step_timeout
        Seconds a query / a learning step may take, waiting for a worker included, unless
        the request asks for another ``timeout``; past it the answer is a 504 and the
        worker is stopped and replaced (a stopped step stores nothing).
    max_timeout
        The largest ``timeout`` a request may ask for.
    max_ground_literals, max_ground_atoms
        The grounding budget of one query (as ``mlncla infer --max-ground-literals`` and
        ``--max-ground-atoms``): the ground network's literals and the table of ground atoms,
        both checked before they are allocated.
    token
        When set, every request must carry ``Authorization: Bearer <token>`` (401
        otherwise), ``/health`` included.
    allowed_hosts
        ``Host`` names accepted besides the loopback ones (``localhost``, ``127.0.0.1``,
        ``[::1]``, any port); any other ``Host`` is refused with 400, which defeats DNS
        rebinding.
    cors_origins
        Origins a browser may call the service from (no CORS headers when empty).
    shutdown_timeout
        Seconds a stop (Ctrl-C, SIGTERM) waits for requests in flight before cancelling
        them (their workers are stopped; a cancelled step stores nothing).

    >>> ServiceOptions(workers=0)
    Traceback (most recent call last):
    ...
    mlncla.options.OptionError: ServiceOptions.workers must be an integer >= 1 or None, got 0
    """

    max_body_bytes: int = 8 * 2**20
    query_cache: int = 256
    workers: int | None = None
    query_timeout: float = 30.0
    step_timeout: float = 300.0
    max_timeout: float = 3600.0
    max_ground_literals: int = GroundingOptions().max_literals
    max_ground_atoms: int = GroundingOptions().max_atoms
    token: str | None = field(default=None, repr=False)  # a secret is never logged
    allowed_hosts: tuple[str, ...] = ()
    cors_origins: tuple[str, ...] = ()
    shutdown_timeout: float = 5.0
    store: StoreOptions = field(default_factory=StoreOptions)

    def __post_init__(self) -> None:
        for name in ("allowed_hosts", "cors_origins"):
            object.__setattr__(self, name, sequence(getattr(self, name), f"ServiceOptions.{name}"))
        validate(
            self,
            max_body_bytes=Integer(low=1),
            query_cache=Integer(low=0),
            workers=Integer(low=1, optional=True),
            query_timeout=Real(low=0, open_low=True),
            step_timeout=Real(low=0, open_low=True),
            max_timeout=Real(low=0, open_low=True),
            max_ground_literals=Integer(low=1),
            max_ground_atoms=Integer(low=1),
            allowed_hosts=Each(_Name()),
            cors_origins=Each(_Name()),
            shutdown_timeout=Real(low=0),
        )
        rule = _Token()
        if not rule.allows(self.token):  # validate() would show the value: a secret
            raise OptionError(
                f"ServiceOptions.token must be {rule.describe()} (the value given is not shown)",
                hint=rule.hint(self.token),
            )

    @property
    def worker_count(self) -> int:
        """The number of worker processes: ``workers``, or the cores this process may use when it is
        None."""
        return default_workers() if self.workers is None else self.workers

    def grounding(self) -> GroundingOptions:
        """The grounding budget of one query: every service limit on grounding is passed
        here, in one place."""
        return GroundingOptions(
            max_literals=self.max_ground_literals,
            max_atoms=self.max_ground_atoms,
            merge_formulas=True,
        )
