"""Numerically stable elementwise functions shared by the layers (numpy only, so the
inference path does not load scipy)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["logistic", "softplus", "unique_integers"]


def softplus(z: ArrayLike) -> NDArray[np.float64]:
    """log(1 + e^z), without overflow for large z."""
    z = np.asarray(z, dtype=np.float64)
    value: NDArray[np.float64] = np.maximum(z, 0.0) + np.log1p(np.exp(-np.abs(z)))
    return value


def logistic(z: ArrayLike) -> NDArray[np.float64]:
    """1 / (1 + e^-z), accurate in both tails (1 - logistic(z) is logistic(-z) exactly,
    with no cancellation).

    >>> logistic([0.0, 40.0, -800.0]).tolist()
    [0.5, 1.0, 0.0]
    >>> float(logistic(-40.0))
    4.248354255291589e-18
    """
    z = np.asarray(z, dtype=np.float64)
    small = np.exp(-np.abs(z))  # never overflows
    value: NDArray[np.float64] = np.where(z >= 0, 1.0 / (1.0 + small), small / (1.0 + small))
    return value


def unique_integers(values: ArrayLike) -> NDArray[np.int64]:
    """The distinct values of an integer array, sorted: ``np.unique`` for integers.

    ``np.unique`` without its ``return_*`` options imports ``numpy.ma`` on its first call
    (numpy >= 2.3), 15-30 ms of every process that answers a query; this sorts instead.

    >>> unique_integers([3, 1, 3, 2, 1]).tolist()
    [1, 2, 3]
    """
    array = np.sort(np.asarray(values, dtype=np.int64).ravel())
    if len(array) < 2:
        return array
    keep = np.empty(len(array), dtype=bool)
    keep[0] = True
    np.not_equal(array[1:], array[:-1], out=keep[1:])
    result: NDArray[np.int64] = array[keep]
    return result
