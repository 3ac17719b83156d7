"""One request's life on the event loop: its body, its deadline, its client.

The loop only routes: a small body is decoded in place (well under a millisecond), a
larger one by a worker; every computation goes to a worker, raced against the deadline
and the client's disconnection (:mod:`mlncla.service.pool`).
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import AsyncIterator, Awaitable
from types import TracebackType
from typing import Any, TypeVar

from pydantic import BaseModel
from starlette.requests import Request

from mlncla.service.decode import decode_body
from mlncla.service.errors import TimeLimitError
from mlncla.service.inputs import ServiceInputError
from mlncla.service.options import ServiceOptions
from mlncla.service.pool import DeadlineExpiredError, WorkerPool, race
from mlncla.service.worker import DecodeTask, Task

__all__ = ["INLINE_BODY_BYTES", "Call"]

INLINE_BODY_BYTES = 64 * 1024  # decoded on the loop below this size (~1 ms at most)

Model = TypeVar("Model", bound=BaseModel)
T = TypeVar("T")

_FLAGS = {"query": "--query-timeout", "learning step": "--step-timeout", "undo": "--step-timeout"}
_READS = ("query", "dashboard page")  # within --query-timeout; they store nothing


class Call:
    """A request to one computing endpoint (``kind``: ``query``, ``learning step``...),
    as ``async with Call(...) as call``."""

    def __init__(self, http: Request, kind: str, pool: WorkerPool, options: ServiceOptions) -> None:
        self.http = http
        self.kind = kind
        self.pool = pool
        self.options = options
        self.started = time.monotonic()
        self.limit = options.query_timeout if kind in _READS else options.step_timeout
        self.gone = asyncio.Event()
        self._watcher: asyncio.Future[None] | None = None

    async def __aenter__(self) -> Call:
        return self

    async def __aexit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        if self._watcher is not None:
            self._watcher.cancel()

    @property
    def deadline(self) -> float:
        """The monotonic time (``time.monotonic``) by which the call must end: its start plus its
        time limit."""
        return self.started + self.limit

    async def decode(self, model: type[Model]) -> Model:
        """The request body as ``model`` (then the client is watched for disconnection).

        Raises
        ------
        RequestSchemaError
            Not JSON, or not the schema (422).
        """
        body = await self.http.body()
        self._watcher = asyncio.ensure_future(self._watch())
        if len(body) <= INLINE_BODY_BYTES:
            return decode_body(model, body)
        decoded: Model = await self.run(DecodeTask(model, body))
        return decoded

    async def _watch(self) -> None:
        # The body is read: the next message is the client's disconnection.
        while True:
            message = await self.http.receive()
            if message["type"] == "http.disconnect":
                self.gone.set()
                return

    def ask_for(self, timeout: float | None) -> None:
        """Use the request's own time limit (counted from its arrival).

        Raises
        ------
        ServiceInputError
            Above the server's maximum.
        """
        if timeout is None:
            return
        if timeout > self.options.max_timeout:
            raise ServiceInputError(
                f"timeout {timeout:g} s is more than this server allows "
                f"({self.options.max_timeout:g} s)",
                hint=f"ask for at most {self.options.max_timeout:g} s, or start the server "
                "with a larger --max-timeout",
            )
        self.limit = timeout

    async def run(self, task: Task) -> Any:
        """What a worker computes for ``task`` within the request's time."""
        try:
            return await self.pool.run(task, deadline=self.deadline, gone=self.gone)
        except DeadlineExpiredError:
            raise self._expired() from None

    async def wait(self, work: Awaitable[T]) -> T:
        """``work`` (e.g. taking a lock), within the request's time."""
        try:
            return await race(work, self.deadline, self.gone)
        except DeadlineExpiredError:
            raise self._expired() from None

    @contextlib.asynccontextmanager
    async def holding(self, lock: asyncio.Lock) -> AsyncIterator[None]:
        """Hold ``lock`` (waiting for it within the request's time)."""
        acquiring = asyncio.ensure_future(lock.acquire())
        try:
            await self.wait(acquiring)
        except BaseException:
            if acquiring.done() and not acquiring.cancelled() and acquiring.exception() is None:
                lock.release()  # taken just as we gave up
            raise
        try:
            yield
        finally:
            lock.release()

    def _expired(self) -> TimeLimitError:
        stored = "; nothing was stored" if self.kind not in _READS else ""
        hint = (
            f'ask for more time with "timeout": SECONDS in the request (at most '
            f"{self.options.max_timeout:g} s here), or start the server with a larger "
            f"{_FLAGS.get(self.kind, '--query-timeout')}"
        )
        if self.kind == "query":
            hint += "; a query about fewer objects, or with more evidence about each, is faster"
        return TimeLimitError(
            f"the {self.kind} did not finish within its time limit of {self.limit:g} s "
            f"and was stopped{stored}",
            hint=hint,
        )
