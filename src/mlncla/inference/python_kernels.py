"""The kernels' Python versions: their own source, run by the interpreter.

:func:`python_version` makes, from a numba dispatcher, a function with the same code whose
calls to other kernels go to *their* Python versions, so that nothing is compiled. Two
things are swapped in so that the draws and the arithmetic are those of the compiled code:

* ``np.exp``, ``np.expm1`` and ``np.log`` are the C library's functions (numba calls them;
  Python's :mod:`math` wraps them), with numba's answers where :mod:`math` raises
  (overflow: ``inf``; ``log(0)``: ``-inf``);
* SplitMix64's step (:func:`mlncla.inference.state.next_uniform`) computes on Python
  integers modulo 2**64 rather than on numpy's unsigned scalars (the same numbers, five
  times faster: it is a third of the uncompiled MC-SAT's time).
"""

from __future__ import annotations

import math
import types
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mlncla.inference import state

__all__ = ["python_version"]

_MASK = (1 << 64) - 1
_GOLDEN, _MIX1, _MIX2 = int(state.GOLDEN), int(state.MIX1), int(state.MIX2)


def _next_uniform(rng: NDArray[np.uint64]) -> float:
    z = (int(rng[0]) + _GOLDEN) & _MASK
    rng[0] = z
    z = ((z ^ (z >> 30)) * _MIX1) & _MASK
    z = ((z ^ (z >> 27)) * _MIX2) & _MASK
    z ^= z >> 31
    return (z >> 11) * (1.0 / 9007199254740992.0)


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
    """numpy as the kernels' Python versions see it (see the module text)."""

    exp = staticmethod(_exp)
    expm1 = staticmethod(_expm1)
    log = staticmethod(_log)

    def __getattr__(self, name: str) -> Any:
        value = getattr(np, name)
        setattr(self, name, value)  # found in the instance from now on
        return value


_NUMPY = _Numpy()
_made: dict[object, Callable[..., Any]] = {state.next_uniform.py_func: _next_uniform}
_module_globals: dict[str, dict[str, Any]] = {}


def python_version(dispatcher: Any) -> Callable[..., Any]:
    """The kernel's Python function, calling the Python versions of the kernels it calls.

    Parameters
    ----------
    dispatcher
        A kernel (a numba dispatcher of this package).

    Returns
    -------
    function
        Called with the kernel's arguments, it does what the compiled kernel does.
    """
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
        if isinstance(value, Dispatcher) and isinstance(namespace[name], Dispatcher):
            namespace[name] = python_version(value)
    return made
