"""The pseudo-likelihood's flip deltas, one ground network at a time, in bounded memory.

For a fully observed world x and every factor (formula grounding) f with atoms A_f, the
change of f's truth value when one atom a of A_f is flipped:

    delta(a, f) = [f true in x with a flipped] - [f true in x]

The PLL's sparse Delta (atoms x formulas) sums these, times the factor's multiplicity, per
(atom, formula). :func:`factor_flips` computes them in one compiled pass over the CSR
arrays of the network, writing only the non-zero entries: its memory is its output, where
the vectorised construction in :mod:`mlncla.learning.pll` (kept as the reference twin)
needs a dozen temporaries the size of the network. Hard factors do not enter Delta: an
atom whose flip would break one is *pinned* (certain given its blanket), and a hard factor
false in x is a violation, reported by its index.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

import mlncla.inference  # noqa: F401  (gives numba a writable cache dir before any compile)

__all__ = ["factor_flips"]


@njit(cache=True)
def _factor_flips(  # type: ignore[no-untyped-def]
    factor_clause_ptr,
    clause_literal_ptr,
    literal_atom,
    literal_positive,
    factor_formula,
    factor_multiplicity,
    formula_hard,
    values,
    out_atom,
    out_formula,
    out_delta,
    pinned,
):
    written = 0
    for f in range(len(factor_clause_ptr) - 1):
        c0, c1 = factor_clause_ptr[f], factor_clause_ptr[f + 1]
        l0, l1 = clause_literal_ptr[c0], clause_literal_ptr[c1]
        before = True
        for c in range(c0, c1):
            satisfied = False
            for k in range(clause_literal_ptr[c], clause_literal_ptr[c + 1]):
                if (values[literal_atom[k]] == 1) == literal_positive[k]:
                    satisfied = True
                    break
            if not satisfied:
                before = False
                break
        formula = factor_formula[f]
        hard = formula_hard[formula]
        if hard and not before:
            return -1 - f
        for i in range(l0, l1):
            atom = literal_atom[i]
            repeated = False
            for j in range(l0, i):
                if literal_atom[j] == atom:
                    repeated = True
                    break
            if repeated:
                continue
            after = True
            for c in range(c0, c1):
                satisfied = False
                for k in range(clause_literal_ptr[c], clause_literal_ptr[c + 1]):
                    true = (values[literal_atom[k]] == 1) == literal_positive[k]
                    if literal_atom[k] == atom:
                        true = not true
                    if true:
                        satisfied = True
                        break
                if not satisfied:
                    after = False
                    break
            if after == before:
                continue
            if hard:
                pinned[atom] = True
                continue
            out_atom[written] = atom
            out_formula[written] = formula
            out_delta[written] = (1.0 if after else -1.0) * factor_multiplicity[f]
            written += 1
    return written


def factor_flips(
    factor_clause_ptr: NDArray[np.int64],
    clause_literal_ptr: NDArray[np.int64],
    literal_atom: NDArray[np.int64],
    literal_positive: NDArray[np.bool_],
    factor_formula: NDArray[np.int64],
    factor_multiplicity: NDArray[np.float64],
    formula_hard: NDArray[np.bool_],
    values: NDArray[np.int8],
    pinned: NDArray[np.bool_],
) -> tuple[NDArray[np.int32], NDArray[np.int32], NDArray[np.float32]] | int:
    """Non-zero (atom, formula, delta) entries of a network's factors in world ``values``;
    sets ``pinned`` for atoms held by hard factors. Returns the index of a hard factor
    false in ``values`` instead, if there is one.

    >>> ptr = np.array([0, 1]); lits = np.array([0, 2])       # one factor: !A v B
    >>> atom, formula, delta = factor_flips(ptr, lits, np.array([0, 1]),
    ...     np.array([False, True]), np.array([0]), np.array([1.0]), np.array([False]),
    ...     np.array([1, 1], dtype=np.int8), np.zeros(2, dtype=bool))
    >>> atom.tolist(), formula.tolist(), delta.tolist()       # flipping B breaks it
    ([1], [0], [-1.0])
    """
    size = len(literal_atom)
    out_atom = np.empty(size, dtype=np.int32)
    out_formula = np.empty(size, dtype=np.int32)
    out_delta = np.empty(size, dtype=np.float32)  # exact: deltas are small integers
    written = _factor_flips(
        factor_clause_ptr,
        clause_literal_ptr,
        literal_atom,
        literal_positive,
        factor_formula,
        factor_multiplicity,
        formula_hard,
        values,
        out_atom,
        out_formula,
        out_delta,
        pinned,
    )
    if written < 0:
        return int(-1 - written)
    # Copies, so the over-allocated buffers are freed.
    return out_atom[:written].copy(), out_formula[:written].copy(), out_delta[:written].copy()
