"""How many threads BLAS may use while weights are learned.

The learning objectives multiply small matrices (a few thousand rows); with OpenBLAS's
default of one thread per core, its threads spin between the calls. On 2 cores,
generative learning of the affordance model costs 2.80 s of CPU with the default and 1.51 s
with one thread (whole process; 1,535 ms against 278 ms in process). Learning therefore
runs with one BLAS thread unless asked otherwise (``LearningOptions.blas_threads``).

A library imported inside the block (scipy.optimize, imported by ``lbfgs`` when it runs,
brings its own OpenBLAS) is not limited by it: code that imports one there runs its
calls inside :func:`same_blas_threads`.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

__all__ = ["blas_threads", "same_blas_threads"]

_ACTIVE: ContextVar[int | None] = ContextVar("blas_threads", default=None)


@contextmanager
def blas_threads(limit: int | None) -> Iterator[None]:
    """Run the block with at most ``limit`` BLAS threads (None: as BLAS is configured).

    >>> import numpy as np
    >>> with blas_threads(1):
    ...     float(np.ones((3, 3)) @ np.ones(3) @ np.ones(3))
    9.0
    """
    if limit is None:
        yield
        return
    from threadpoolctl import threadpool_limits

    token = _ACTIVE.set(limit)
    try:
        with threadpool_limits(limits=limit, user_api="blas"):
            yield
    finally:
        _ACTIVE.reset(token)


@contextmanager
def same_blas_threads() -> Iterator[None]:
    """The limit of the enclosing :func:`blas_threads` block, applied again: to the BLAS
    libraries loaded since it began (none if there is no such block)."""
    with blas_threads(_ACTIVE.get()):
        yield
