"""Options of the structure search (Alchemy's ``learnstruct`` defaults) and its error."""

from __future__ import annotations

from dataclasses import dataclass, fields

from mlncla.errors import MlnclaError

__all__ = ["StructureError", "StructureOptions"]

WEIGHTINGS = ("predicate", "none")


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
    time_budget
        Stop searching for further clauses once this many seconds have passed (the clause
        search under way finishes; pruning and the final fit follow). ``None``: no limit.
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
        generative weight learning (Alchemy: 100, every predicate weighted equally).
    prune
        At the end, remove every added clause whose removal does not lower the score.
    """

    beam_size: int = 5
    penalty: float = 0.01
    max_variables: int = 6
    max_literals: int = 6
    min_weight: float = 0.01
    max_clauses: int | None = None
    time_budget: float | None = None
    max_iterations: int = 10
    best_unchanged_limit: int = 2
    estimated_best: int = 10
    max_candidates: int = 50_000
    max_groundings: int = 2_000_000
    constants: bool = True
    max_domain_constants: int = 100
    constant_units: bool = True
    prior_stdev: float = 100.0
    pll_weighting: str = "predicate"
    prune: bool = True

    def __post_init__(self) -> None:
        positive_ints = (
            "beam_size",
            "max_variables",
            "max_literals",
            "max_iterations",
            "best_unchanged_limit",
            "estimated_best",
            "max_candidates",
            "max_groundings",
            "max_domain_constants",
        )
        for name in positive_ints:
            _positive_int(name, getattr(self, name))
        if self.max_clauses is not None:
            _positive_int("max_clauses", self.max_clauses)
        budget = self.time_budget
        if budget is not None and (
            isinstance(budget, bool) or not isinstance(budget, int | float) or not budget > 0
        ):
            raise StructureError(
                f"time_budget must be a number of seconds > 0 or None, not {budget!r}"
            )
        for name in ("penalty", "min_weight"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not value >= 0:
                raise StructureError(f"{name} must be a number >= 0, not {value!r}")
        stdev = self.prior_stdev
        if isinstance(stdev, bool) or not isinstance(stdev, int | float) or not stdev > 0:
            raise StructureError(f"prior_stdev must be a number > 0, not {stdev!r}")
        if self.pll_weighting not in WEIGHTINGS:
            raise StructureError(
                f"pll_weighting must be one of {', '.join(WEIGHTINGS)}, not {self.pll_weighting!r}"
            )

    def describe(self) -> str:
        """``name=value`` for every option, in declaration order."""
        return ", ".join(f"{f.name}={getattr(self, f.name)!r}" for f in fields(self))


def _positive_int(name: str, value: object) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise StructureError(f"{name} must be an integer >= 1, not {value!r}")
