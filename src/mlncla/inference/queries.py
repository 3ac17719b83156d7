"""Which atoms a query asks for, and the evidence it is answered against (Alchemy's rules).

A query names whole predicates (``Smokes``), ground atoms (``Smokes(Bob)``) or patterns
(``Friends(Anna,x)``). As in Alchemy's ``infer``, every queried predicate is open world:
its atoms the evidence does not list are unknown, and those the query does not name are
summed out, so ``Smokes(Bob)`` gets the marginal it has in the answer to ``Smokes``.
Queried atoms the evidence gives are not inferred (a warning names the ground ones).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mlncla.errors import InferenceError
from mlncla.model.evidence import MAX_GROUND_ATOMS, Database, Evidence, Truth
from mlncla.model.inputs import database_list
from mlncla.model.mln import MLN
from mlncla.model.query import QueryAtom
from mlncla.model.typing import undeclared_predicate
from mlncla.numeric import unique_integers
from mlncla.options import sequence
from mlncla.syntax.query import parse_query

__all__ = ["ResolvedQuery", "resolve_query"]


@dataclass(frozen=True, eq=False)
class ResolvedQuery:
    """The evidence to ground against and the ids of the queried atoms (sorted; some may
    be evidence); ``ground`` holds the ids named by ground queries."""

    evidence: Evidence
    atoms: NDArray[np.int64]
    ground: NDArray[np.int64]

    def given_warnings(self, values: NDArray[np.int8]) -> list[str]:
        """A message per ground query atom that the evidence fixes."""
        given = self.ground[values[self.ground] != Truth.UNKNOWN]
        names = self.evidence.index.format_atoms(given)
        return [
            f"query atom {name} is given in the evidence "
            f"({'true' if values[i] == Truth.TRUE else 'false'}); it is not inferred"
            for name, i in zip(names, given.tolist(), strict=True)
        ]


def resolve_query(
    mln: MLN,
    evidence: Evidence | Sequence[Database],
    query: Iterable[str | QueryAtom],
    *,
    max_atoms: int = MAX_GROUND_ATOMS,
) -> ResolvedQuery:
    """Parse ``query`` and build the evidence it is answered against (of at most
    ``max_atoms`` ground atoms, when it is built here).

    Raises
    ------
    GroundingLimitError
        The evidence to build would have more than ``max_atoms`` ground atoms.
    InferenceError
        No query given.
    MlnSyntaxError, UndeclaredPredicateError, ArityError, DomainError
        A query is malformed or does not fit the model.
    """
    items = list(sequence(query, "query", of="predicate names, atoms or patterns"))
    if not items:
        raise InferenceError("no query predicates given", hint="pass query=['Pred', ...]")
    texts = [q for q in items if isinstance(q, str)]
    queries = [q for q in items if isinstance(q, QueryAtom)]
    queries += parse_query(texts) if texts else []
    for q in queries:
        if not mln.signature.has_predicate(q.predicate):
            raise undeclared_predicate(q.predicate, mln.signature, None)
    built = _evidence_for(mln, evidence, frozenset(q.predicate for q in queries), max_atoms)
    ground = [q.atom_ids(built.index) for q in queries if q.is_ground]
    return ResolvedQuery(
        evidence=built,
        atoms=unique_integers(np.concatenate([q.atom_ids(built.index) for q in queries])),
        ground=unique_integers(np.concatenate(ground)) if ground else np.zeros(0, dtype=np.int64),
    )


def _evidence_for(
    mln: MLN, evidence: Evidence | Sequence[Database], query: frozenset[str], max_atoms: int
) -> Evidence:
    if isinstance(evidence, Evidence):
        if query <= evidence.query:
            return evidence
        return evidence.rebuilt(mln.signature, query, max_atoms)
    databases = database_list(evidence, "evidence")
    return Evidence.from_databases(mln.signature, databases, query=query, max_atoms=max_atoms)
