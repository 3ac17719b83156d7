"""Beam search for the best clause to add (Kok & Domingos 2005, Alchemy's ``beamSearch``).

::

    beam <- clauses of the current MLN (unit clauses included)
    repeat until the beam is empty, or the best clause is unchanged for
           best_unchanged_limit iterations, or max_iterations:
        candidates <- refinements of the beam's clauses (add / remove a literal, flip a sign)
        screen every candidate (its own weight learned, the rest fixed)
        re-score the estimated_best best (their neighbours' weights re-learned too)
        gain(c) = score gain - penalty * |c|
        beam <- the beam_size best with gain > 0 and |weight| >= min_weight
        best <- the estimated_best best clauses seen so far
    return best

Scores are memoized across searches: one stays valid while z (the Delta rows times the
weights) is unchanged on the rows it depends on, and adding a clause changes z only on
the rows of the clause and of its re-learned neighbours.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mlncla.structure.candidates import Language, refinements
from mlncla.structure.clauses import Clause
from mlncla.structure.columns import ColumnCache
from mlncla.structure.options import StructureOptions
from mlncla.structure.scoring import PllState, Relearned

__all__ = ["BeamSearch", "ScoredClause"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class ScoredClause:
    """A candidate clause scored by local re-learning: its column in the :class:`ColumnCache`, its
    gain in pseudo-log-likelihood net of the length penalty, and the re-learned weights that give
    that gain."""

    column: int  # in the ColumnCache
    clause: Clause
    gain: float  # net of the length penalty
    change: Relearned  # the weights that give it

    @property
    def weight(self) -> float:
        """The weight the clause gets when added."""
        return self.change.weight


class BeamSearch:
    """One search configuration; :meth:`best_clauses` runs a beam search from a state."""

    def __init__(
        self,
        language: Language,
        cache: ColumnCache,
        options: StructureOptions,
        known: Iterable[Clause] = (),
        *,
        scored: Iterable[str] | None = None,
    ) -> None:
        self.language = language
        # Clauses without a scored predicate have empty Delta columns: never worth it.
        self._scored = frozenset(language.predicates if scored is None else scored)
        self.cache = cache
        self.options = options
        self._known = set(known)  # canonical clauses never proposed (already in the MLN)
        self._excluded = np.zeros(0, dtype=bool)
        self._refined: dict[Clause, list[Clause]] = {}
        self._sizes: dict[Clause, int] = {}
        self._bindings: dict[Clause, int] = {}
        self._state: PllState | None = None
        self._screen = np.zeros(0)
        self._exact: dict[int, ScoredClause] = {}
        self.screened = 0
        self.evaluated = 0

    def exclude(self, clause: Clause) -> None:
        """Never propose ``clause`` (canonical) again, e.g. once it is in the MLN."""
        self._known.add(clause)
        column = self.cache.find(clause)
        if column is not None and column < len(self._excluded):
            self._excluded[column] = True

    # -- candidates ----------------------------------------------------------------------
    def refine(self, clause: Clause) -> list[Clause]:
        """Every clause one refinement operator away from ``clause`` (canonical, deduplicated;
        computed once per clause)."""
        known = self._refined.get(clause)
        if known is None:
            known = refinements(clause, self.language)
            self._refined[clause] = known
        return known

    def _size(self, family: Clause) -> int:
        size = self._sizes.get(family)
        if size is None:
            size = family.family_size(self.language.signature)
            self._sizes[family] = size
        return size

    def _groundings(self, family: Clause) -> int:
        count = self._bindings.get(family)
        if count is None:
            count = self.cache.groundings(family)
            self._bindings[family] = count
        return count

    def candidates(self, beam: Iterable[Clause]) -> NDArray[np.int64]:
        """Column ids of the refinements of ``beam``, within the candidate budget."""
        families = sorted(
            dict.fromkeys(f for clause in beam for f in self.refine(clause)), key=self._size
        )
        budget = self.options.max_candidates
        parts = []
        for family in families:
            if not any(lit.predicate in self._scored for lit in family.literals):
                continue
            size = self._size(family)
            if size > budget:
                log.debug("skipping %d candidates of %s (over the budget)", size, family)
                continue
            if self._groundings(family) > self.options.max_groundings:
                log.debug("skipping %s (too many groundings)", family)
                continue
            budget -= size
            parts.append(self.cache.family(family))
        self._grow()
        if not parts:
            return np.zeros(0, dtype=np.int64)
        ids = np.unique(np.concatenate(parts))
        return ids[~self._excluded[ids]]

    def _grow(self) -> None:
        new = len(self.cache) - len(self._excluded)
        if new > 0:
            start = len(self._excluded)
            fresh = [self.cache.clause(c) in self._known for c in range(start, len(self.cache))]
            self._excluded = np.concatenate((self._excluded, np.array(fresh, dtype=bool)))
            self._screen = np.concatenate((self._screen, np.full(new, np.nan)))

    # -- memoized scores -----------------------------------------------------------------
    def _sync(self, state: PllState) -> None:
        if state is self._state:
            return
        self._grow()
        previous, self._state = self._state, state
        if previous is None or len(previous.z) != len(state.z):
            self._screen[:] = np.nan
            self._exact.clear()
            return
        changed = previous.z != state.z
        everything = self.cache.matrix()
        owner = np.repeat(np.arange(everything.shape[1]), np.diff(everything.indptr))
        touched = np.bincount(
            owner, changed[everything.indices], minlength=everything.shape[1]
        ).astype(bool)
        self._screen[touched[: len(self._screen)]] = np.nan
        for column in [c for c, s in self._exact.items() if changed[s.change.rows].any()]:
            del self._exact[column]

    def _screened(self, state: PllState, ids: NDArray[np.int64]) -> NDArray[np.float64]:
        missing = ids[np.isnan(self._screen[ids])]
        if len(missing):
            gains, _ = state.screen(self.cache.matrix(missing))
            self._screen[missing] = gains
            self.screened += len(missing)
        return np.asarray(self._screen[ids])

    def _exactly(self, state: PllState, column: int) -> ScoredClause:
        scored = self._exact.get(column)
        if scored is None:
            change = state.relearn_with(*self.cache.column(column))
            self.evaluated += 1
            clause = self.cache.clause(column)
            scored = ScoredClause(
                column, clause, change.gain - self.options.penalty * len(clause), change
            )
            self._exact[column] = scored
        return scored

    # -- the search ----------------------------------------------------------------------
    def best_clauses(self, state: PllState, seeds: Sequence[Clause]) -> list[ScoredClause]:
        """The best clauses found from ``seeds``, best first (empty if none gains)."""
        options = self.options
        keep = max(options.estimated_best, options.beam_size)
        self._sync(state)
        best: list[ScoredClause] = []
        beam: list[Clause] = list(seeds)
        unchanged = 0
        for _ in range(options.max_iterations):
            if not beam or unchanged >= options.best_unchanged_limit:
                break
            ids = self.candidates(beam)
            if not len(ids):
                break
            lengths = self.cache.lengths()[ids]
            net = self._screened(state, ids) - options.penalty * lengths
            order = np.argsort(-net, kind="stable")[:keep]
            scored = [self._exactly(state, int(ids[i])) for i in order]
            admissible = sorted(
                (s for s in scored if s.gain > 0 and abs(s.weight) >= options.min_weight),
                key=lambda s: -s.gain,
            )
            beam = [s.clause for s in admissible[: options.beam_size]]
            previous = best[0] if best else None
            merged = {s.column: s for s in (*best, *admissible)}
            best = sorted(merged.values(), key=lambda s: -s.gain)[: options.estimated_best]
            if best and (previous is None or best[0].gain > previous.gain):
                unchanged = 0
            else:
                unchanged += 1
        return best
