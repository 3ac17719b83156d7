"""How the cumulative learner learns: :class:`LearnerConfig`, one frozen validated object."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from mlncla.knowledge.counts import COUNT_MODES
from mlncla.knowledge.strategies import STRATEGIES, TRAINING_MODES, Strategy, training_of
from mlncla.options import Flag, Integer, OneOf, Real, Rule, sequence, validate

__all__ = ["PRIOR_MEANS", "LearnerConfig"]

PRIOR_MEANS = ("stored", "zero")


class _Names(Rule):
    def allows(self, value: Any) -> bool:
        return all(isinstance(name, str) and name for name in value)

    def describe(self) -> str:
        return "predicate names"


class _Lines(Rule):
    def allows(self, value: Any) -> bool:
        return all(isinstance(line, str) for line in value)

    def describe(self) -> str:
        return "lines of text"


@dataclass(frozen=True, kw_only=True)
class LearnerConfig:
    """How the cumulative learner learns.

    strategy
        ``naive``, ``conservative``, ``balanced`` (paper), ``bayes``, ``laplace``,
        ``laplace-full`` or ``online``, or any registered.
    query
        Query predicates: categories with one are trained discriminatively on them.
    count_mode
        Evidence count z: ``predicate`` (paper) or ``literal``.
    structure_threshold
        Structure-learn when the known fraction of the step's elements is at least this
        (1.0: only when everything is known); ``None`` never structure-learns.
    structure_min_atoms, structure_max_scored
        Bounds on a structure step: it runs only on a step of at least this many ground
        atoms (a step with fewer -- one re-observed object has about ten -- cannot support
        a new clause, and is weight-learned instead), and stops searching for clauses once
        this many candidates have been scored (0: no limit). A count, not a time, so the
        knowledge learned does not depend on the machine or its load.
    prior_stdev, prior_mean
        The training prior, as Alchemy's ``learnwts`` on a category written out with its
        current weights: stdev 2 discriminative, 100 generative; ``prior_mean="stored"``
        centres each formula's prior on its stored weight (``"zero"``: on 0, for
        comparison). The ``bayes`` strategy narrows the stdev with the evidence count.
    unit_clauses
        Train a unit clause per query predicate in each category trained
        discriminatively (Alchemy's ``learnwts`` adds them by default), kept as triplets.
        Off by default: on the affordance data it gains 0.004-0.007 test AUC but loses
        calibration (test log-likelihood per atom -0.34 -> -0.39 with ``naive``), since
        every category learns the base rate on its own and the query MLN adds them up.
    training
        How a weight-learning step trains the touched categories: ``"category"`` (the
        paper's: each one alone, as a standalone MLN), ``"joint"`` (together, in one MLN
        with every other category's formulas fixed at their stored weights) or
        ``"online"`` (as joint, ``online_passes`` AdaGrad steps of size ``online_rate``
        from the stored weights, AdaGrad's per-formula sums of squared gradients kept in
        the knowledge base from step to step). ``None``: the strategy's default
        (``laplace``: joint, ``online``: online, the paper's strategies: category).
        The defaults (rate 1, 3 passes) were chosen on the training objects only
        (``benchmarks/tune_online.py``: streams of 30, scored on the other 10).
        ``"osl"``: online structure learning (:mod:`mlncla.knowledge.osl`, docs/osl.md):
        clauses found by pathfinding from the query atoms the MAP state gets wrong, then
        the online steps with the L1 penalty ``osl_l1`` on every weight.
    modes
        ``osl``: mode declaration lines (``mode IsA(+, #)``, :mod:`mlncla.structure.modes`);
        a predicate without one gets the default (``#`` for declared domains, ``-`` else).
    osl_max_literals, osl_max_paths, osl_max_clauses
        ``osl``: the longest clause (literals), the paths followed from one wrong atom,
        the clauses added in one step. Counts, so that a step never depends on time.
    osl_l1, osl_min_weight
        ``osl``: the L1 penalty of AdaGrad-FB, and the weight below which (in absolute
        value) a single-formula clause the step trained is retired.
    osl_margin
        ``osl``: the margin of the loss-augmented MAP state that finds the wrong atoms
        (0: the plain MAP state).
    """

    strategy: str = "balanced"
    query: tuple[str, ...] = ()
    count_mode: str = "predicate"
    structure_threshold: float | None = 1.0
    structure_min_atoms: int = 50
    structure_max_scored: int = 20_000
    prior_stdev: float | None = None
    prior_mean: str = "stored"
    unit_clauses: bool = False
    max_iterations: int = 1000
    exact_max_atoms: int = 12
    training: str | None = None
    online_passes: int = 3
    online_rate: float = 1.0
    modes: tuple[str, ...] = ()
    osl_max_literals: int = 3
    osl_max_paths: int = 200
    osl_max_clauses: int = 300
    osl_l1: float = 0.01
    osl_min_weight: float = 0.01
    osl_margin: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "query", sequence(self.query, "LearnerConfig.query", of="predicate names")
        )
        object.__setattr__(
            self, "modes", sequence(self.modes, "LearnerConfig.modes", of="mode lines")
        )
        validate(
            self,
            strategy=OneOf(*STRATEGIES.names()),
            query=_Names(),
            count_mode=OneOf(*COUNT_MODES),
            structure_threshold=Real(low=0.0, high=1.0, optional=True),
            structure_min_atoms=Integer(low=0),
            structure_max_scored=Integer(low=0),  # 0: no limit
            prior_stdev=Real(low=0.0, open_low=True, optional=True),
            prior_mean=OneOf(*PRIOR_MEANS),
            unit_clauses=Flag(),
            max_iterations=Integer(low=1),
            exact_max_atoms=Integer(low=0, high=30),
            training=OneOf(None, *TRAINING_MODES),
            online_passes=Integer(low=1),
            online_rate=Real(low=0.0, open_low=True),
            modes=_Lines(),
            osl_max_literals=Integer(low=2, high=6),
            osl_max_paths=Integer(low=1),
            osl_max_clauses=Integer(low=0),
            osl_l1=Real(low=0.0),
            osl_min_weight=Real(low=0.0),
            osl_margin=Real(low=0.0),
        )

    def describe(self) -> str:
        """One line: the strategy and the training prior, as ``kb show`` prints them."""
        stdev = "2 / 100" if self.prior_stdev is None else f"{self.prior_stdev:g}"
        mean = "stored weight" if self.prior_mean == "stored" else "0"
        return (
            f"strategy {self.strategy}, prior N({mean}, stdev {stdev}), "
            f"unit clauses {'on' if self.unit_clauses else 'off'}, "
            f"evidence counts {self.count_mode}, query {', '.join(self.query) or '-'}, "
            f"training {self.training_mode}"
        )

    @classmethod
    def from_stored(cls, values: dict[str, Any]) -> LearnerConfig:
        """The configuration a knowledge base stored (as ``dataclasses.asdict``).

        Knowledge bases written before structure steps were bounded by a count stored a
        time budget in seconds: it is dropped, and the count budget's default applies.
        """
        return cls(**{k: v for k, v in values.items() if k != "structure_time_budget"})

    @property
    def strategy_object(self) -> Strategy:
        """The registered :class:`Strategy` named by ``strategy``."""
        return STRATEGIES.get(self.strategy)

    @property
    def training_mode(self) -> str:
        """The training mode in effect: the configured one or the strategy's default."""
        return self.training or training_of(self.strategy_object)
