"""The ground network: formula groundings that evidence leaves undecided, as CSR arrays.

A *factor* is one grounding of one formula; it is true iff all its clauses are (weights
belong to formulas, never split over clauses). Only undecided factors are stored; those
decided by evidence are counted per formula in ``true_counts``/``false_counts``.

Layout (all numpy, no per-grounding objects)::

    factor_formula[f]                 formula index of factor f
    factor_multiplicity[f]            identical groundings merged into f
    factor_clause_ptr[f]:[f+1]        its clauses
    clause_literal_ptr[c]:[c+1]       the literals of clause c
    literal_atom[l], literal_positive[l]
    block_ptr[b]:[b+1] -> block_atoms  exactly-one blocks over unknown atoms

A network grounded with ``GroundingOptions(merge_formulas=True)`` merges identical
one-clause factors of *different* formulas (as Alchemy does); then a factor's weight is a
sum over its *terms*::

    factor_term_ptr[f]:[f+1] -> term_formula[t], term_multiplicity[t]

and ``factor_formula``/``factor_multiplicity`` name only the first term. Use
:meth:`GroundNetwork.factor_weights` (inference does); per-formula counts (learning) need a
network without formula merging (``merged_formulas`` is False), which is the default.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mlncla.grounding.merge import FactorArrays
from mlncla.model.atom_index import AtomIndex
from mlncla.model.mln import MLN

__all__ = ["GroundNetwork"]


@dataclass(frozen=True, eq=False)
class GroundNetwork:
    """The undecided factors (:class:`FactorArrays`, the CSR layout above) with the
    evidence they were grounded against, the blocks and the per-formula counts of the
    factors evidence decided. The factor arrays are read through properties of the same
    names (``network.literal_atom``)."""

    mln: MLN
    index: AtomIndex
    evidence: NDArray[np.int8]
    factors: FactorArrays
    block_ptr: NDArray[np.int64]
    block_atoms: NDArray[np.int64]
    true_counts: NDArray[np.float64]
    false_counts: NDArray[np.float64]

    @property
    def factor_formula(self) -> NDArray[np.int64]:
        """Formula index of each factor (the first term's, when formulas are merged)."""
        return self.factors.factor_formula

    @property
    def factor_multiplicity(self) -> NDArray[np.float64]:
        """Identical groundings merged into each factor (first term only, if formulas merged)."""
        return self.factors.factor_multiplicity

    @property
    def factor_clause_ptr(self) -> NDArray[np.int64]:
        """CSR pointer: factor ``f`` has clauses ``factor_clause_ptr[f]`` to ``[f + 1]``."""
        return self.factors.factor_clause_ptr

    @property
    def clause_literal_ptr(self) -> NDArray[np.int64]:
        """CSR pointer: clause ``c`` has literals ``clause_literal_ptr[c]`` to ``[c + 1]``."""
        return self.factors.clause_literal_ptr

    @property
    def literal_atom(self) -> NDArray[np.int64]:
        """Ground atom id of each literal."""
        return self.factors.literal_atom

    @property
    def literal_positive(self) -> NDArray[np.bool_]:
        """Sign of each literal: True for an atom, False for a negated atom."""
        return self.factors.literal_positive

    @property
    def factor_term_ptr(self) -> NDArray[np.int64] | None:
        """CSR pointer from factors into the term arrays; None unless formulas were merged."""
        return self.factors.factor_term_ptr

    @property
    def term_formula(self) -> NDArray[np.int64] | None:
        """Formula index of each term of a merged factor; None unless formulas were merged."""
        return self.factors.term_formula

    @property
    def term_multiplicity(self) -> NDArray[np.float64] | None:
        """Multiplicity of each term of a merged factor; None unless formulas were merged."""
        return self.factors.term_multiplicity

    @property
    def merged_formulas(self) -> bool:
        """Whether factors of different formulas were merged (see the module docstring)."""
        return self.term_formula is not None

    @property
    def factor_count(self) -> int:
        """The number of undecided factors."""
        return len(self.factor_formula)

    @property
    def clause_count(self) -> int:
        """The number of clauses over all factors."""
        return len(self.clause_literal_ptr) - 1

    @property
    def literal_count(self) -> int:
        """The number of literals over all clauses."""
        return len(self.literal_atom)

    @property
    def block_count(self) -> int:
        """The number of exactly-one blocks."""
        return len(self.block_ptr) - 1

    @property
    def factor_hard(self) -> NDArray[np.bool_]:
        """Whether each factor grounds a hard formula (first term only, if formulas merged)."""
        return self.mln.hard[self.factor_formula]

    def factor_weights(self, weights: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """Weight of each factor: the sum of its terms' formula weight x multiplicity."""
        w = self.mln.weights if weights is None else np.asarray(weights, dtype=np.float64)
        if self.factor_term_ptr is None or self.term_formula is None:
            return w[self.factor_formula] * self.factor_multiplicity
        assert self.term_multiplicity is not None
        term_factor = np.repeat(
            np.arange(self.factor_count, dtype=np.int64), np.diff(self.factor_term_ptr)
        )
        summed = np.bincount(
            term_factor,
            weights=w[self.term_formula] * self.term_multiplicity,
            minlength=self.factor_count,
        )
        return summed.astype(np.float64)

    def factor_terms(self, factor: int) -> list[tuple[int, float]]:
        """The (formula, multiplicity) pairs whose weights make up ``factor``'s weight."""
        if self.factor_term_ptr is None or self.term_formula is None:
            return [(int(self.factor_formula[factor]), float(self.factor_multiplicity[factor]))]
        assert self.term_multiplicity is not None
        span = slice(self.factor_term_ptr[factor], self.factor_term_ptr[factor + 1])
        return list(
            zip(
                self.term_formula[span].tolist(),
                self.term_multiplicity[span].tolist(),
                strict=True,
            )
        )

    def unknown_atoms(self) -> NDArray[np.int64]:
        """Ids of the ground atoms that the evidence leaves unknown, ascending."""
        return np.flatnonzero(self.evidence == -1).astype(np.int64)

    def factor_atoms(self, factor: int) -> NDArray[np.int64]:
        """Distinct atoms of one factor."""
        first = self.clause_literal_ptr[self.factor_clause_ptr[factor]]
        last = self.clause_literal_ptr[self.factor_clause_ptr[factor + 1]]
        return np.unique(self.literal_atom[first:last])

    def literal_factor(self) -> NDArray[np.int64]:
        """For every literal, the factor it belongs to."""
        clause_factor = np.repeat(
            np.arange(self.factor_count, dtype=np.int64), np.diff(self.factor_clause_ptr)
        )
        return np.repeat(clause_factor, np.diff(self.clause_literal_ptr))
