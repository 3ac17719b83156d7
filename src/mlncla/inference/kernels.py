"""The sampling kernels as the drivers call them: compiled, or uncompiled while they build.

numba compiles a kernel the first time it is called and keeps the machine code in its cache
(:mod:`mlncla.inference._numba_cache`). Compiling all of them costs about 25 s of CPU, once
after every install or upgrade -- numba's type inference and lowering of about 27 functions,
not LLVM's optimisation -- while loading them from the cache costs under a second. So that
the first sampled query after an install does not wait for that, each entry point the
drivers call is a :class:`Kernel`, which on its first call with given argument types:

* runs the compiled code if this process or numba's cache has it for those types;
* otherwise runs the kernel's own Python source -- the same functions, with the calls
  between kernels resolved to their Python versions and ``np.exp``, ``np.expm1`` and
  ``np.log`` to the C library's functions the compiled code calls -- and starts, once, a
  background process (:mod:`mlncla.inference.kernel_build`) that compiles every kernel into
  the cache at low priority, one such build at a time per cache (a lock file);
* asks again at its next call (the drivers call per batch of at most 64 rows), at most
  every ``POLL_SECONDS``: once the build is over, the compiled code is loaded and the run
  goes on with it. The state lives in the arrays and the random stream in ``D.rng``, so a
  run that changes over mid-way gives the same answer as one that ran compiled throughout.

``MLNCLA_KERNELS`` chooses: ``auto`` (the default, as above), ``compile`` (compile in this
process on first use and wait, numba's own behaviour) or ``python`` (never compile).
"""

from __future__ import annotations

import logging
import math
import os
import subprocess
import sys
import time
import types
from typing import Any

import numpy as np

from mlncla.errors import InferenceError
from mlncla.inference import gibbs, mcsat, state
from mlncla.inference import walksat as walksat_module
from mlncla.inference.kernel_build import build_running, cache_directory, holding_build_lock

__all__ = [
    "MODES",
    "POLL_SECONDS",
    "Kernel",
    "gibbs_sweeps",
    "kernel_mode",
    "maxwalksat",
    "mcsat_iterations",
    "python_version",
    "random_world",
    "recount",
    "reset_requirements",
    "walksat",
]

logger = logging.getLogger(__name__)

MODES = ("auto", "compile", "python")
POLL_SECONDS = 0.5
NOTICE = (
    "the sampling kernels are not compiled yet (first use after an install or upgrade): "
    "compiling them in the background (about half a minute); until then they run "
    "uncompiled, with the same results, slower on large networks"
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


# --- the kernels' Python versions -------------------------------------------------------


def _exp(x: float) -> float:
    try:
        return math.exp(x)
    except OverflowError:
        return math.inf


def _expm1(x: float) -> float:
    try:
        return math.expm1(x)
    except OverflowError:
        return math.inf


def _log(x: float) -> float:
    if x > 0.0:
        return math.log(x)
    return -math.inf if x == 0.0 else math.nan


class _Numpy:
    """numpy, with the scalar functions the kernels call answering as the compiled code
    (numba calls the C library's exp, expm1 and log, which Python's math module wraps)."""

    exp = staticmethod(_exp)
    expm1 = staticmethod(_expm1)
    log = staticmethod(_log)

    def __getattr__(self, name: str) -> Any:
        return getattr(np, name)


_NUMPY = _Numpy()
_made: dict[object, types.FunctionType] = {}
_module_globals: dict[str, dict[str, Any]] = {}


def python_version(dispatcher: Any) -> types.FunctionType:
    """The kernel's Python function, calling the Python versions of the kernels it calls."""
    from numba.core.dispatcher import Dispatcher

    function = dispatcher.py_func
    if function in _made:
        return _made[function]
    namespace = _module_globals.get(function.__module__)
    if namespace is None:
        namespace = dict(function.__globals__)
        namespace["np"] = _NUMPY
        _module_globals[function.__module__] = namespace
    made = types.FunctionType(
        function.__code__, namespace, function.__name__, function.__defaults__
    )
    _made[function] = made
    for name, value in function.__globals__.items():
        if isinstance(value, Dispatcher) and not isinstance(namespace[name], types.FunctionType):
            namespace[name] = python_version(value)
    return made


# --- the background build, as this process sees it --------------------------------------


class _Build:
    """Whether a build of the cache is under way; starts one (once per process)."""

    def __init__(self) -> None:
        self.process: subprocess.Popen[bytes] | None = None
        self.started = False
        self.checked = -math.inf
        self.over = False

    def start(self) -> None:
        if self.started:
            return
        self.started = True
        logger.warning(NOTICE)
        self.process = subprocess.Popen(
            [sys.executable, "-m", "mlncla.inference.kernel_build"],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,  # it outlives a short command (and its Ctrl-C)
        )
        self.checked = time.monotonic()

    def finished(self) -> bool:
        """True once no build is running (ours or another process's), asked at most every
        ``POLL_SECONDS``."""
        if self.over:
            return True
        now = time.monotonic()
        if now - self.checked < POLL_SECONDS:
            return False
        self.checked = now
        if self.process is not None and self.process.poll() is None:
            return False
        if build_running(cache_directory()):
            return False
        self.over = True
        return True


_build = _Build()


class Kernel:
    """A compiled kernel, called from Python: compiled when it can be, else its Python
    version (see the module text).

    Parameters
    ----------
    dispatcher
        The numba dispatcher (``@njit(cache=True)`` function).
    """

    __slots__ = ("_python", "_ready", "dispatcher")

    def __init__(self, dispatcher: Any) -> None:
        self.dispatcher = dispatcher
        self._ready = False
        self._python: types.FunctionType | None = None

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
        if mode == "python" or (mode == "auto" and _build.started and not _build.finished()):
            return self.call_python(*args)
        if mode == "auto":
            signature = tuple(self.dispatcher.typeof_pyval(a) for a in args)
            if not self._load(signature):
                if not _build.started:
                    _build.start()
                    return self.call_python(*args)
                # the build is over and did not give these types: compile them here, as
                # numba would, holding the lock so that no other process writes the cache
                with holding_build_lock(cache_directory()):
                    self.dispatcher.compile(signature)
        self._ready = True
        return self.dispatcher(*args)

    def call_python(self, *args: Any) -> Any:
        """Run the kernel's Python version (whatever the mode)."""
        if self._python is None:
            self._python = python_version(self.dispatcher)
        with np.errstate(over="ignore"):  # SplitMix64 computes modulo 2**64
            return self._python(*args)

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
maxwalksat = Kernel(walksat_module.maxwalksat)
mcsat_iterations = Kernel(mcsat.mcsat_iterations)
gibbs_sweeps = Kernel(gibbs.gibbs_sweeps)
