"""Options of the structure search (Alchemy's ``learnstruct`` defaults) and its error."""

from __future__ import annotations

from dataclasses import dataclass, fields

from mlncla.errors import MlnclaError
from mlncla.learning.pll import WEIGHTINGS
from mlncla.options import Flag, Integer, OneOf, Real, validate

__all__ = ["StructureError", "StructureOptions"]


class StructureError(MlnclaError, ValueError):
    """Structure learning was given options or data it cannot use."""


@dataclass(frozen=True, kw_only=True)
class StructureOptions:
    """Knobs of :func:`~mlncla.structure.learn_structure`, validated on construction.

    beam_size, penalty, max_variables, max_literals, min_weight
        Alchemy's ``-beamSize 5``, ``-penaltyPerPred 0.01``, ``-maxVars 6``,
        ``-maxNumPredicates 6``, ``-minWt 0.01``.
    max_clauses
        Stop after adding this many clauses (``None``: when no clause improves the score).
    max_scored
        Stop searching for further clauses once this many candidates have been scored
        (screened; the clause search under way finishes, pruning and the final fit
        follow). ``None``: no limit. A count, never a time: the same data and options give
        the same clauses and weights whatever the machine or its load.
    max_iterations
        Beam-search iterations (refinement rounds) per clause searched for.
    best_unchanged_limit
        A beam search ends when its best clause has not changed for this many
        iterations (Alchemy's ``-bestGainUnchangedLimit 2``).
    estimated_best
        Candidates per iteration re-scored with their neighbours' weights re-learned,
        after all are screened with only their own weight (Alchemy's
        ``-numEstBestClauses 10``).
    max_candidates
        At most this many candidate clauses per beam-search iteration; clause families
        (clauses with constants of a domain) are admitted smallest first.
    max_groundings
        Skip candidate families with more groundings than this (bindings of all their
        variables and constants, summed over worlds); Alchemy samples groundings instead.
    constants, max_domain_constants
        Let clauses name constants of declared domains of at most this many constants.
    constant_units
        Start with a unit clause per constant too (``HasAffordance(o, +a)``), as one
        ``+`` template per predicate, so the search spends its clauses on rules rather
        than on per-constant base rates.
    prior_stdev, pll_weighting
        Gaussian prior N(0, stdev^2) on every weight and the PLL's atom weighting, as in
        weight learning (``None``: 100 generative, as Alchemy, 2 discriminative; every
        predicate weighted equally).
    discriminative
        Score candidates by the held-out conditional log-likelihood of the query
        predicates given the evidence, with ``+``-template candidates
        (``structure.discriminative``), instead of the pseudo-log-likelihood.
    folds, seed
        The discriminative score's held-out folds (query atoms grouped by their first
        argument) and the seed that shuffles the groups into them.
    prune
        At the end, remove every added clause whose removal does not lower the score.
    """

    beam_size: int = 5
    penalty: float = 0.01
    max_variables: int = 6
    max_literals: int = 6
    min_weight: float = 0.01
    max_clauses: int | None = None
    max_scored: int | None = None
    max_iterations: int = 10
    best_unchanged_limit: int = 2
    estimated_best: int = 10
    max_candidates: int = 50_000
    max_groundings: int = 2_000_000
    constants: bool = True
    max_domain_constants: int = 100
    constant_units: bool = True
    prior_stdev: float | None = None
    pll_weighting: str = "predicate"
    prune: bool = True
    discriminative: bool = False
    folds: int = 5
    seed: int = 0

    def __post_init__(self) -> None:
        positive = Integer(low=1)
        validate(
            self,
            beam_size=positive,
            penalty=Real(low=0),
            max_variables=positive,
            max_literals=positive,
            min_weight=Real(low=0),
            max_clauses=Integer(low=1, optional=True),
            max_scored=Integer(low=1, optional=True),
            max_iterations=positive,
            best_unchanged_limit=positive,
            estimated_best=positive,
            max_candidates=positive,
            max_groundings=positive,
            constants=Flag(),
            max_domain_constants=positive,
            constant_units=Flag(),
            prior_stdev=Real(low=0, open_low=True, optional=True),
            pll_weighting=OneOf(*WEIGHTINGS),
            prune=Flag(),
            discriminative=Flag(),
            folds=Integer(low=2),
            seed=Integer(low=0),
        )

    @property
    def resolved_prior_stdev(self) -> float:
        """The prior's stdev in effect: the given one, or 2 discriminative, 100 generative."""
        if self.prior_stdev is not None:
            return self.prior_stdev
        return 2.0 if self.discriminative else 100.0

    def describe(self) -> str:
        """``name=value`` for every option, in declaration order."""
        return ", ".join(f"{f.name}={getattr(self, f.name)!r}" for f in fields(self))
