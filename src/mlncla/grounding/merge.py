"""Merging identical one-clause groundings of one formula (``P(x) v P(y)`` at x, y = A, B
and B, A gives the same clause twice): one factor with a multiplicity instead."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["merge_single_clause_factors"]


def merge_single_clause_factors(
    literals_per_clause: NDArray[np.int64],
    literal_atom: NDArray[np.int64],
    literal_positive: NDArray[np.bool_],
    factor_formula: NDArray[np.int64],
) -> tuple[
    NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_], NDArray[np.int64], NDArray[np.float64]
]:
    """Factors with one clause each, as CSR pieces -> the same with duplicates merged.

    Returns literals per clause, literal atoms, literal signs, factor formulas and
    multiplicities; the first occurrence of each distinct factor keeps its place.
    """
    n = len(literals_per_clause)
    width = int(literals_per_clause.max())
    codes = literal_atom * 2 + literal_positive.astype(np.int64)
    starts = np.concatenate(([0], np.cumsum(literals_per_clause)[:-1]))
    table = np.full((n, width + 1), -1, dtype=np.int64)
    row = np.repeat(np.arange(n), literals_per_clause)
    column = np.arange(len(codes)) - np.repeat(starts, literals_per_clause)
    table[row, column + 1] = codes
    table[:, 1:].sort(axis=1)
    table[:, 0] = factor_formula
    # Cheap screen first: a row hash; if no two hashes collide, no two rows are equal.
    multipliers = (np.arange(width + 1, dtype=np.uint64) * np.uint64(0x9E3779B97F4A7C15)) | 1
    with np.errstate(over="ignore"):
        hashes = np.sort((table.astype(np.uint64) * multipliers).sum(axis=1))
    if np.all(hashes[1:] != hashes[:-1]):
        return literals_per_clause, literal_atom, literal_positive, factor_formula, np.ones(n)
    _, first, counts = np.unique(table, axis=0, return_index=True, return_counts=True)
    if len(first) == n:
        return literals_per_clause, literal_atom, literal_positive, factor_formula, np.ones(n)
    order = np.argsort(first)
    kept = table[first[order]]
    mask = kept[:, 1:] >= 0
    flat = kept[:, 1:][mask]
    return (
        mask.sum(axis=1).astype(np.int64),
        flat // 2,
        (flat % 2).astype(bool),
        kept[:, 0],
        counts[order].astype(np.float64),
    )
