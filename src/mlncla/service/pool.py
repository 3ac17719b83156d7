"""The worker processes, seen from the server's event loop.

Each task goes to an idle worker; the loop awaits the reply without blocking (a thread
per busy worker waits on its pipe) and races it against the request's deadline and the
client's disconnection. A worker that runs out of time, whose client went away, or
whose request was cancelled is killed (the only way to stop a computation in Python)
and replaced by a fresh one. Workers are started with ``forkserver`` where the system
has it (forked from a clean process that has already imported mlncla, so a replacement
is ready in milliseconds; never forked from the threaded server), ``spawn`` elsewhere.
"""

from __future__ import annotations

import asyncio
import heapq
import itertools
import logging
import multiprocessing
import time
from collections.abc import Awaitable
from concurrent.futures import ThreadPoolExecutor
from multiprocessing.connection import Connection
from multiprocessing.context import BaseContext
from multiprocessing.process import BaseProcess
from pathlib import Path
from typing import Any, TypeVar

from mlncla.errors import MlnclaError
from mlncla.service import worker as worker_module
from mlncla.service.errors import WorkerCrashedError
from mlncla.service.worker import DecodeTask, LearnTask, QueryTask, ReadTask, Reply, Task
from mlncla.store import StoreOptions

__all__ = [
    "ClientGoneError",
    "DeadlineExpiredError",
    "WorkerInternalError",
    "WorkerPool",
    "WorkerReplyError",
    "race",
]

log = logging.getLogger(__name__)

_STARTUP_SECONDS = 120.0  # a worker imports nothing new, but a loaded machine is slow
_STOP_SECONDS = 2.0  # for a worker to leave after its pipe is closed, before it is killed

T = TypeVar("T")


class DeadlineExpiredError(Exception):
    """The request's deadline passed (its worker, if it had one, was killed)."""


class ClientGoneError(Exception):
    """The client disconnected (its worker, if it had one, was killed)."""


class WorkerReplyError(Exception):
    """A task ended in an :class:`~mlncla.errors.MlnclaError`: its HTTP status and body."""

    def __init__(self, status: int, body: dict[str, Any]) -> None:
        super().__init__(body.get("text"))
        self.status = status
        self.body = body


class WorkerInternalError(Exception):
    """A bug in a worker (its traceback is logged by the server)."""


def _context() -> BaseContext:
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload([worker_module.__name__])
        return context
    return multiprocessing.get_context("spawn")


class _Worker:
    def __init__(self, process: BaseProcess, connection: Connection) -> None:
        self.process = process
        self.connection = connection

    def exchange(self, task: Task) -> Reply:
        """Send a task and wait for its reply (in a thread: this blocks)."""
        self.connection.send(task)
        reply: Reply = self.connection.recv()
        return reply

    def kill(self) -> None:
        # The pipe stays open: a thread may be blocked on it, and sees EOF when the
        # process is gone; reap() closes it.
        self.process.kill()

    def reap(self, timeout: float) -> None:
        """Wait for the process to end (killing it after ``timeout``), close the pipe."""
        self.process.join(timeout)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(timeout)
        self.connection.close()

    def describe_exit(self) -> str:
        code = self.process.exitcode
        if code is None:
            return "still running"
        if code < 0:
            return f"killed by signal {-code}" + (": out of memory?" if code == -9 else "")
        return f"exit code {code}"


def _start(context: BaseContext, path: Path, options: StoreOptions) -> _Worker:
    """A new worker, once it has opened the knowledge base (blocks: run in a thread)."""
    parent, child = context.Pipe()
    process = context.Process(  # type: ignore[attr-defined]
        target=worker_module.run, args=(child, path, options), daemon=True, name="mlncla-worker"
    )
    process.start()
    child.close()  # the worker holds the only other end: its death is our EOF
    worker = _Worker(process, parent)
    try:
        if not parent.poll(_STARTUP_SECONDS):
            raise MlnclaError(f"a worker did not start within {_STARTUP_SECONDS:g} s")
        reply = parent.recv()
    except (EOFError, OSError):
        worker.reap(_STOP_SECONDS)
        raise WorkerCrashedError(
            f"a worker process stopped while starting ({worker.describe_exit()})",
            hint="see the server log for the reason",
        ) from None
    except BaseException:
        worker.kill()
        worker.reap(_STOP_SECONDS)
        raise
    if reply[0] != "ready":
        worker.reap(_STOP_SECONDS)  # it has left
        raise WorkerReplyError(reply[1], reply[2])
    return worker


class _Idle:
    """Idle workers, handed to waiting tasks by priority (lowest first), then in order of
    arrival: decoding a body (quick) before a step, a step before a query, so that a
    stream of queries neither holds up the writers nor a refusal."""

    def __init__(self) -> None:
        self._workers: list[_Worker] = []
        self._waiting: list[tuple[int, int, asyncio.Future[_Worker]]] = []
        self._order = itertools.count()

    def __len__(self) -> int:
        return len(self._workers)

    def put(self, worker: _Worker) -> None:
        while self._waiting:
            _, _, future = heapq.heappop(self._waiting)
            if not future.done():  # not given up
                future.set_result(worker)
                return
        self._workers.append(worker)

    def take_all(self) -> list[_Worker]:
        workers, self._workers = self._workers, []
        return workers

    async def get(self, priority: int) -> _Worker:
        if self._workers:  # then no one waits: put() serves waiters first
            return self._workers.pop(0)
        future: asyncio.Future[_Worker] = asyncio.get_running_loop().create_future()
        heapq.heappush(self._waiting, (priority, next(self._order), future))
        try:
            return await future
        except asyncio.CancelledError:
            if future.done() and not future.cancelled():
                self.put(future.result())  # handed over just as the task gave up
            raise


_PRIORITY: dict[type, int] = {DecodeTask: 0, LearnTask: 1, QueryTask: 2, ReadTask: 2}


class WorkerPool:
    """``size`` worker processes over the knowledge base at ``path``."""

    def __init__(self, path: Path, *, size: int, store: StoreOptions) -> None:
        self.path = path
        self.size = size
        self._store = store
        self._context = _context()
        # Threads block on the workers' pipes (one per busy worker) and start workers.
        self._threads = ThreadPoolExecutor(2 * size + 2, thread_name_prefix="mlncla-pool")
        self._workers: set[_Worker] = set()
        self._idle = _Idle()
        self._starting: set[asyncio.Future[None]] = set()
        self._closing = False

    @property
    def pids(self) -> list[int]:
        """The worker processes' ids."""
        return sorted(w.process.pid for w in self._workers if w.process.pid is not None)

    @property
    def idle(self) -> int:
        """How many workers are ready for a task now."""
        return len(self._idle)

    async def start(self) -> None:
        """Start every worker and wait until each has opened the knowledge base.

        Raises
        ------
        MlnclaError
            A worker could not open the knowledge base (the error it met).
        """
        loop = asyncio.get_running_loop()
        started = await asyncio.gather(
            *(self._run_thread(loop, _start) for _ in range(self.size)), return_exceptions=True
        )
        for result in started:
            if isinstance(result, _Worker):
                self._workers.add(result)
                self._idle.put(result)
        for result in started:
            if isinstance(result, BaseException):
                await self.close()
                if isinstance(result, WorkerReplyError):
                    raise MlnclaError(result.body["message"], hint=result.body["hint"])
                raise result

    def _run_thread(self, loop: asyncio.AbstractEventLoop, start: Any) -> Awaitable[_Worker]:
        return loop.run_in_executor(self._threads, start, self._context, self.path, self._store)

    async def run(self, task: Task, *, deadline: float, gone: asyncio.Event) -> Any:
        """The value a worker computes for ``task``.

        Raises
        ------
        DeadlineExpiredError
            ``deadline`` (``time.monotonic()``) passed, waiting for a worker or computing.
        ClientGoneError
            ``gone`` was set (the client disconnected).
        WorkerReplyError, WorkerInternalError, WorkerCrashedError
            The task failed: bad input, a bug, the worker died.
        """
        getter = asyncio.ensure_future(self._idle.get(_PRIORITY[type(task)]))
        try:
            worker = await race(getter, deadline, gone)
        except BaseException:
            if getter.done() and not getter.cancelled() and getter.exception() is None:
                self._idle.put(getter.result())  # got one just as we gave up
            raise
        loop = asyncio.get_running_loop()
        exchange = loop.run_in_executor(self._threads, worker.exchange, task)
        exchange.add_done_callback(_retrieve)  # a killed worker's reply is not awaited
        try:
            reply = await race(exchange, deadline, gone)
        except BaseException as error:
            if isinstance(error, EOFError | OSError):
                # Its pipe closed: it is ending; wait for its exit status, to say why.
                await loop.run_in_executor(self._threads, worker.process.join, _STOP_SECONDS)
                self._retire(worker)
                raise WorkerCrashedError(
                    f"the worker computing this request stopped ({worker.describe_exit()})",
                    hint="the request may need more memory than the server has; nothing "
                    "was stored (GET /history shows the last step)",
                ) from None
            self._retire(worker)  # out of time, client gone, or cancelled: stop computing
            raise
        self._idle.put(worker)
        if reply[0] == "ok":
            return reply[1]
        if reply[0] == "error":
            raise WorkerReplyError(reply[1], reply[2])
        log.error("internal error in a worker:\n%s", reply[2])
        raise WorkerInternalError(reply[1])

    def _retire(self, worker: _Worker) -> None:
        """Kill a worker and start its replacement (in the background)."""
        worker.kill()
        self._workers.discard(worker)
        loop = asyncio.get_running_loop()
        reaped = loop.run_in_executor(self._threads, worker.reap, _STOP_SECONDS)
        reaped.add_done_callback(_retrieve)
        if self._closing:
            return
        future = asyncio.ensure_future(self._replace(loop))
        self._starting.add(future)
        future.add_done_callback(self._starting.discard)

    async def _replace(self, loop: asyncio.AbstractEventLoop) -> None:
        try:
            worker = await self._run_thread(loop, _start)
        except Exception as error:  # the pool is one worker short until the next one
            log.error("cannot start a replacement worker: %s", error)
            return
        if self._closing:
            worker.connection.close()  # it leaves
            await loop.run_in_executor(self._threads, worker.reap, _STOP_SECONDS)
            return
        self._workers.add(worker)
        self._idle.put(worker)

    async def close(self) -> None:
        """Stop every worker: idle ones leave when their pipe closes, busy ones are killed."""
        self._closing = True
        if self._starting:
            await asyncio.gather(*self._starting, return_exceptions=True)
        workers, self._workers = list(self._workers), set()
        idle = set(self._idle.take_all())
        for worker in workers:
            if worker in idle:
                worker.connection.close()
            else:
                worker.kill()
        loop = asyncio.get_running_loop()
        await loop.run_in_executor(self._threads, _reap, workers)
        self._threads.shutdown(wait=False)


def _reap(workers: list[_Worker]) -> None:
    deadline = time.monotonic() + _STOP_SECONDS
    for worker in workers:
        worker.reap(max(0.0, deadline - time.monotonic()))


def _retrieve(future: asyncio.Future[Any]) -> None:
    if not future.cancelled():
        future.exception()  # seen: asyncio does not log it as never retrieved


async def race(work: Awaitable[T], deadline: float, gone: asyncio.Event) -> T:
    """``work``'s result, unless the deadline passes or ``gone`` is set first."""
    job = asyncio.ensure_future(work)
    watcher = asyncio.ensure_future(gone.wait())
    try:
        done, _ = await asyncio.wait(
            {job, watcher},
            timeout=max(0.0, deadline - time.monotonic()),
            return_when=asyncio.FIRST_COMPLETED,
        )
    except BaseException:
        job.cancel()
        raise
    finally:
        watcher.cancel()
    if job in done:
        return job.result()
    job.cancel()
    raise ClientGoneError() if gone.is_set() else DeadlineExpiredError()
