"""What a query asks for: every atom of a predicate, one ground atom, or a pattern.

Alchemy's ``-q`` takes ``Smokes`` (every ground atom of the predicate), ``Smokes(Bob)``
(that ground atom) and ``Friends(Stan,x)`` (the atoms matching a pattern: a lower-case
argument is a variable, a repeated variable asks for equal constants).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mlncla.model.atom_index import AtomIndex
from mlncla.model.typing import check_atom_signature, constant_outside_domain

__all__ = ["QueryAtom"]


@dataclass(frozen=True, slots=True)
class QueryAtom:
    """One query: ``args`` None for the whole predicate, else one term per argument, with
    the positions in ``variables`` holding variable names and the others constants.

    >>> QueryAtom("Friends", ("Stan", "x"), frozenset({1})).is_ground
    False
    >>> str(QueryAtom("Smokes", ("Bob",)))
    'Smokes(Bob)'
    """

    predicate: str
    args: tuple[str, ...] | None = None
    variables: frozenset[int] = frozenset()

    @property
    def is_ground(self) -> bool:
        """True if the query names one ground atom (all arguments constants)."""
        return self.args is not None and not self.variables

    @property
    def is_predicate(self) -> bool:
        """True if the query asks for every atom of its predicate (no constant, no
        repeated variable)."""
        if self.args is None:
            return True
        return len(self.variables) == len(self.args) == len(set(self.args))

    def __str__(self) -> str:
        return self.predicate if self.args is None else f"{self.predicate}({','.join(self.args)})"

    def atom_ids(self, index: AtomIndex) -> NDArray[np.int64]:
        """The ids of the ground atoms this query names, in id order.

        Raises
        ------
        UndeclaredPredicateError, ArityError, DomainError
            The predicate, its arity or a constant does not fit ``index.signature``.
        """
        signature = index.signature
        if self.args is not None or not signature.has_predicate(self.predicate):
            check_atom_signature(self.predicate, len(self.args or ()), signature, None)
        span = index.span_of(self.predicate)
        ids = np.arange(span.start, span.stop, dtype=np.int64)
        if self.is_predicate:
            return ids
        assert self.args is not None
        shape = index.shapes[self.predicate]
        positions = np.unravel_index(ids - span.start, shape)
        keep = np.ones(len(ids), dtype=bool)
        first_of: dict[str, int] = {}
        domains = signature.predicate(self.predicate).domains
        for k, (term, domain) in enumerate(zip(self.args, domains, strict=True)):
            if k in self.variables:
                if term in first_of:
                    keep &= positions[k] == positions[first_of[term]]
                first_of.setdefault(term, k)
                continue
            position = signature.constant_index(domain).get(term)
            if position is None:
                raise constant_outside_domain(
                    term, domain, signature, None, f"argument {k + 1} of query '{self}'"
                )
            keep &= positions[k] == position
        return ids[keep]
