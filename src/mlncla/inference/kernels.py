"""The sampling kernels as the drivers call them: compiled, or uncompiled while they build.

numba compiles a kernel the first time it is called and keeps the machine code in its cache
(:mod:`mlncla.inference._numba_cache`). Compiling all of them costs about 25-35 s of CPU,
once after every install or upgrade -- numba's type inference and lowering of about 27
functions, not LLVM's optimisation -- while loading them from the cache costs under a
second. So that the first sampled query after an install does not wait for that, each
entry point the drivers call is a :class:`Kernel`, which on its first call with given
argument types:

* runs the compiled code if this process or numba's cache has it for those types;
* otherwise runs the kernel's Python version (:mod:`mlncla.inference.python_kernels`: its
  own source, interpreted, drawing the same numbers) and starts, once, a background process
  (:mod:`mlncla.inference.kernel_build`) that compiles every kernel into the cache, one
  such build at a time per cache (a lock file);
* asks again at its next call (the drivers call per batch of at most 64 rows), at most
  every ``POLL_SECONDS``: once the build is over, the compiled code is loaded and the run
  goes on with it. The state lives in the arrays and the random stream in ``D.rng``, so a
  run that changes over mid-way gives the same answer as one that ran compiled throughout.

The interpreted kernels are about a hundred times slower than the compiled ones: worth it
for a small query, not for a large one. So the Python versions run only while this
process's time in them, with the current run's projected to its end (from the progress
the drivers report, :func:`note_progress`), stays within ``PYTHON_BUDGET_SECONDS`` of CPU,
and a MaxWalkSAT call (one call, not interrupted) only up to ``MAX_PYTHON_FLIPS`` flips;
past that the process waits for the build (sleeping: the CPU goes to the build) and goes
on compiled.

``MLNCLA_KERNELS`` chooses: ``auto`` (the default, as above), ``compile`` (compile in this
process on first use and wait, numba's own behaviour) or ``python`` (never compile).
"""

from __future__ import annotations

import logging
import math
import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from mlncla.errors import InferenceError
from mlncla.inference import gibbs, mcsat, state
from mlncla.inference import walksat as walksat_module
from mlncla.inference.kernel_build import (
    build_running,
    cache_directory,
    holding_build_lock,
    report_progress,
    start_build,
)
from mlncla.inference.python_kernels import python_version

__all__ = [
    "MAX_PYTHON_FLIPS",
    "MODES",
    "POLL_SECONDS",
    "PYTHON_BUDGET_SECONDS",
    "PYTHON_ROWS",
    "Kernel",
    "gibbs_sweeps",
    "kernel_mode",
    "maxwalksat",
    "mcsat_iterations",
    "note_progress",
    "random_world",
    "recount",
    "reset_requirements",
    "walksat",
]

logger = logging.getLogger(__name__)

MODES = ("auto", "compile", "python")
POLL_SECONDS = 0.5
PYTHON_BUDGET_SECONDS = 3.0
MAX_PYTHON_FLIPS = 30_000  # MaxWalkSAT's flips in one uncompiled call, at most
PYTHON_ROWS = 4  # samples per uncompiled call, between looks at the budget
NOTICE = (
    "the sampling kernels are not compiled yet (first use after an install or upgrade): "
    "compiling them in the background (about half a minute, once); meanwhile small "
    "queries run them uncompiled (the same results) and large ones wait for the build"
)


def kernel_mode() -> str:
    """The kernel mode chosen by ``MLNCLA_KERNELS`` (``auto`` when unset).

    Raises
    ------
    InferenceError
        If ``MLNCLA_KERNELS`` is set to something else than ``auto``, ``compile``, ``python``.
    """
    mode = os.environ.get("MLNCLA_KERNELS", "") or "auto"
    if mode not in MODES:
        raise InferenceError(
            f"MLNCLA_KERNELS={mode!r} is not a kernel mode",
            hint="set it to one of auto (default), compile, python, or unset it",
        )
    return mode


# --- the background build, as this process sees it --------------------------------------


class _Build:
    """Whether a build of the cache is under way; starts one (once per process)."""

    def __init__(self) -> None:
        self.started = False
        self.checked = -math.inf
        self.over = False

    def start(self) -> None:
        if self.started:
            return
        self.started = True
        directory = cache_directory()
        if directory is None:  # numba cannot cache here: nothing to build, compile in place
            self.over = True
            return
        logger.warning(NOTICE)
        start_build(directory)
        self.checked = time.monotonic()

    def finished(self) -> bool:
        """True once no build holds the lock (this process's or another's), asked at most
        every ``POLL_SECONDS``."""
        if self.over:
            return True
        now = time.monotonic()
        if now - self.checked < POLL_SECONDS:
            return False
        self.checked = now
        if build_running(cache_directory()):
            return False
        self.over = True
        return True

    def wait(self) -> None:
        """Sleep until the build is over."""
        logger.info("waiting for the sampling kernels' build to finish")
        while not self.finished():
            report_progress(cache_directory())
            time.sleep(POLL_SECONDS / 2)


_build = _Build()


class _Outlook:
    """The CPU spent in the Python versions, and how far the current run is."""

    def __init__(self) -> None:
        self.spent = 0.0  # in this process
        self.before_run = 0.0  # of it, before the current run
        self.done = 0  # rows of the current run done ...
        self.total = 0  # ... of its total (0: not told; then the budget is for the process)

    def allows_python(self, more: int = 0) -> bool:
        """Whether the budget allows going on in Python, ``more`` rows past ``done``."""
        run = self.spent - self.before_run
        fraction = (self.done + more) / self.total if self.total > 0 else 1.0
        projected = run / fraction if fraction > 0.0 else run
        return self.before_run + projected <= PYTHON_BUDGET_SECONDS


_outlook = _Outlook()


def note_progress(done: int, total: int) -> None:
    """Tell the kernels how far a driver's run is: ``done`` of ``total`` rows (0 at its
    start), to project the time the Python versions would take to finish it."""
    if done == 0:
        _outlook.before_run = _outlook.spent
    _outlook.done, _outlook.total = done, total


def _any_call(*args: Any) -> bool:
    return True


def _few_flips(S: Any, D: Any, tries: int, max_flips: int, *rest: Any) -> bool:
    # MaxWalkSAT runs all its flips unless every factor is satisfied: in Python about
    # 20 us each, so that 30,000 take about the budget
    return tries * max_flips <= MAX_PYTHON_FLIPS


class Kernel:
    """A compiled kernel, called from Python: compiled when it can be, else its Python
    version (see the module text).

    Parameters
    ----------
    dispatcher
        The numba dispatcher (``@njit(cache=True)`` function).
    fits
        Called with a call's arguments: whether the Python version may run it (a call is
        not interrupted to change over; default: any call).
    rows
        The arguments that are arrays of rows, if a call on rows ``a:b`` of each, then on
        rows ``b:``, does what one call does (the rows are sampled one after the other
        from the state in ``D``; the results add up): such a call can change over
        mid-way.
    """

    __slots__ = ("_python", "_ready", "dispatcher", "fits", "rows")

    def __init__(
        self,
        dispatcher: Any,
        fits: Callable[..., bool] | None = None,
        rows: tuple[int, ...] = (),
    ) -> None:
        self.dispatcher = dispatcher
        self.fits = fits or _any_call
        self.rows = rows
        self._ready = False
        self._python: Callable[..., Any] | None = None

    @property
    def compiled(self) -> bool:
        """Whether the calls go to the compiled code."""
        return self._ready

    def __call__(self, *args: Any) -> Any:
        if self._ready:
            return self.dispatcher(*args)
        return self._first(args)

    def _first(self, args: tuple[Any, ...]) -> Any:
        mode = kernel_mode()
        if mode == "python":
            return self.call_python(*args)
        if mode == "auto":
            if not _build.started:
                if build_running(cache_directory()):
                    _build.start()  # another process is building: load nothing meanwhile
                elif not self._load(self._signature(args)):
                    _build.start()
            if _build.started and not _build.finished():
                if _outlook.allows_python() and self.fits(*args):
                    return self._python_while_allowed(args)
                _build.wait()
        return self._compiled(args, mode)

    def _compiled(self, args: tuple[Any, ...], mode: str) -> Any:
        if mode == "auto":
            signature = self._signature(args)
            if not self._load(signature):
                # the build is over and did not give these types: compile them here, as
                # numba would, holding the lock so that no other process writes the cache
                with holding_build_lock(cache_directory()):
                    self.dispatcher.compile(signature)
        self._ready = True
        return self.dispatcher(*args)

    def _python_while_allowed(self, args: tuple[Any, ...]) -> Any:
        """The call in Python, ``PYTHON_ROWS`` rows at a time while the budget allows (one
        batch of a large network may take longer than the build), the rest compiled."""
        if not self.rows:
            return self.call_python(*args)
        count = len(args[self.rows[0]])
        result = 0
        start = 0
        while start < count:
            if start > 0 and not _outlook.allows_python(start):
                _build.wait()
                return result + self._compiled(self._rows(args, start, count), "auto")
            stop = min(start + PYTHON_ROWS, count)
            result += self.call_python(*self._rows(args, start, stop))
            start = stop
        return result

    def _rows(self, args: tuple[Any, ...], start: int, stop: int) -> tuple[Any, ...]:
        return tuple(a[start:stop] if i in self.rows else a for i, a in enumerate(args))

    def _signature(self, args: tuple[Any, ...]) -> tuple[Any, ...]:
        return tuple(self.dispatcher.typeof_pyval(a) for a in args)

    def call_python(self, *args: Any) -> Any:
        """Run the kernel's Python version (whatever the mode)."""
        if self._python is None:
            self._python = python_version(self.dispatcher)
        started = time.process_time()
        try:
            with np.errstate(over="ignore"):  # unsigned arithmetic wraps, as compiled
                return self._python(*args)
        finally:
            _outlook.spent += time.process_time() - started

    def _load(self, signature: tuple[Any, ...]) -> bool:
        """Take the compiled code from this process or from numba's cache, if there."""
        from numba.core.compiler_lock import global_compiler_lock

        dispatcher = self.dispatcher
        if signature in dispatcher.overloads:
            return True
        with global_compiler_lock:  # as numba's own Dispatcher.compile does
            compiled = dispatcher._cache.load_overload(signature, dispatcher.targetctx)
            if compiled is None:
                return False
            if not compiled.objectmode:
                dispatcher.targetctx.insert_user_function(
                    compiled.entry_point, compiled.fndesc, [compiled.library]
                )
            dispatcher.add_overload(compiled)
        return True


random_world = Kernel(state.random_world)
recount = Kernel(state.recount)
reset_requirements = Kernel(state.reset_requirements)
walksat = Kernel(walksat_module.walksat)
maxwalksat = Kernel(walksat_module.maxwalksat, _few_flips)
mcsat_iterations = Kernel(mcsat.mcsat_iterations, rows=(2, 3))
gibbs_sweeps = Kernel(gibbs.gibbs_sweeps, rows=(2, 3))
