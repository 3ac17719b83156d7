"""The options of :func:`~mlncla.learning.learn_weights`, validated on construction."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from mlncla.learning.optimizers import OPTIMIZERS
from mlncla.learning.pll import CHUNK_LITERALS, FLIPS, MAX_LITERALS, WEIGHTINGS
from mlncla.model.evidence import MAX_GROUND_ATOMS
from mlncla.options import Flag, Integer, OneOf, Real, Rule, validate

__all__ = ["CURVATURES", "DEFAULTS", "METHODS", "PRIOR_MEANS", "LearningOptions"]

METHODS = ("generative", "discriminative")
CURVATURES = ("none", "diagonal", "full")
PRIOR_MEANS = ("input", "zero")
# Alchemy's defaults per method (learnwts -g / -d)
DEFAULTS: dict[str, dict[str, Any]] = {
    "generative": {"optimizer": "lbfgs", "prior_stdev": 100.0},
    "discriminative": {"optimizer": "pscg", "prior_stdev": 2.0},
}


def _numbers(value: Any) -> tuple[float, ...] | None:
    """``value`` as a tuple of floats if it is a sequence (or array) of numbers."""
    if isinstance(value, str | bytes) or not hasattr(value, "__iter__"):
        return None
    try:
        return tuple(float(v) for v in value)
    except (TypeError, ValueError):
        return None


class _Stdev(Rule):
    def allows(self, value: Any) -> bool:
        if value is None:
            return True
        if isinstance(value, int | float) and not isinstance(value, bool):
            return value > 0 and math.isfinite(value)
        numbers = _numbers(value)
        return numbers is not None and all(v > 0 and math.isfinite(v) for v in numbers)

    def describe(self) -> str:
        return "a number > 0, one per formula, or None (the method's default)"


class _Mean(Rule):
    def allows(self, value: Any) -> bool:
        if isinstance(value, str):
            return value in PRIOR_MEANS
        numbers = _numbers(value)
        return numbers is not None and all(math.isfinite(v) for v in numbers)

    def describe(self) -> str:
        return f"one of {', '.join(repr(m) for m in PRIOR_MEANS)} or one mean per formula"


@dataclass(frozen=True, kw_only=True)
class LearningOptions:
    """How :func:`~mlncla.learning.learn_weights` learns.

    method
        ``"discriminative"`` (CLL of the query predicates given the rest; exact on
        components of at most ``exact_max_atoms`` query atoms) or ``"generative"``
        (weighted pseudo-log-likelihood of all predicates, or of the query ones if given).
    optimizer
        ``pscg`` (discriminative default), ``lbfgs`` (generative default), ``newton``,
        ``perceptron``, ``adagrad`` (``max_iterations`` fixed-rate steps); None: the
        method's default.
    prior_stdev, prior_mean
        Gaussian prior N(mean, stdev^2) on every free weight; stdev defaults to 2
        (discriminative) or 100 (generative), as in Alchemy (a number, or one per
        formula). ``prior_mean`` is ``"input"`` (as Alchemy's ``learnwts``: each formula's
        prior is centred on the weight the input MLN gives it, 0 for a formula written
        without one), ``"zero"``, or one value per formula.
    warm_start
        Start from the MLN's current weights (else from zero).
    max_iterations, gradient_tolerance
        When the optimizer stops.
    add_units
        Add a unit clause per predicate first (Alchemy does by default).
    separate_databases
        Treat each database as its own world (Alchemy's ``-multipleDatabases``).
    pll_weighting
        Generative: ``predicate`` (every predicate counts equally, Alchemy) or ``none``.
    exact_max_atoms, samples, seed
        Discriminative: components with more query atoms than this are not enumerated;
        their expected counts come from ``samples`` MC-SAT samples per iteration.
    curvature
        ``"diagonal"`` or ``"full"``: also return the precision of the Laplace
        approximation of the posterior at the learned weights, the Hessian of the negative
        log posterior (exact for enumerated components, the sampled covariance of the
        counts otherwise); ``"none"`` (default) skips it.
    learning_rate
        Step size of the fixed-rate optimizers (``perceptron``, ``adagrad``); None: 0.01.
    l1_penalty
        ``adagrad`` only: the L1 penalty l1 |w| of its forward-backward steps (OSL's), which
        drives the weights the data does not support to exactly 0; 0 (default): none.
    blas_threads
        Threads BLAS may use while learning (default 1: its matrices are small, and more
        threads spin; see :mod:`mlncla.learning.threads`); None: as BLAS is configured.
    max_ground_atoms
        Refuse a training world of more ground atoms than this (its atom table is sized
        before it is allocated; as ``GroundingOptions.max_atoms`` for inference).
    max_ground_literals, chunk_literals
        Generative: refuse (``GroundingLimitError``) when the groundings whose truth one
        flip can change, as the join enumerates them, would hold more literals than
        ``max_ground_literals``; they are evaluated ``chunk_literals`` at a time (memory).
    pll_flips
        Generative: ``"streamed"`` (default) enumerates only the groundings one flip can
        change, in chunks; ``"network"`` grounds every binding in memory (the naive twin,
        for comparison: its memory follows the product of the domains).

    >>> LearningOptions(method="generative").resolved_optimizer
    'lbfgs'
    """

    method: str = "discriminative"
    optimizer: str | None = None
    prior_stdev: float | tuple[float, ...] | None = None
    prior_mean: str | tuple[float, ...] = "input"
    warm_start: bool = True
    max_iterations: int = 1000
    gradient_tolerance: float = 1e-6
    add_units: bool = False
    separate_databases: bool = False
    pll_weighting: str = "predicate"
    exact_max_atoms: int = 12
    samples: int = 200
    seed: int = 0
    curvature: str = "none"
    learning_rate: float | None = None
    l1_penalty: float = 0.0
    blas_threads: int | None = 1
    max_ground_atoms: int = MAX_GROUND_ATOMS
    max_ground_literals: int = MAX_LITERALS
    chunk_literals: int = CHUNK_LITERALS
    pll_flips: str = "streamed"

    def __post_init__(self) -> None:
        validate(
            self,
            method=OneOf(*METHODS),
            optimizer=OneOf(None, *OPTIMIZERS.names()),
            prior_stdev=_Stdev(),
            prior_mean=_Mean(),
            warm_start=Flag(),
            max_iterations=Integer(low=1),
            gradient_tolerance=Real(low=0.0, open_low=True),
            add_units=Flag(),
            separate_databases=Flag(),
            pll_weighting=OneOf(*WEIGHTINGS),
            exact_max_atoms=Integer(low=0, high=30),
            samples=Integer(low=1),
            seed=Integer(),
            curvature=OneOf(*CURVATURES),
            learning_rate=Real(low=0.0, open_low=True, optional=True),
            l1_penalty=Real(low=0.0),
            blas_threads=Integer(low=1, optional=True),
            max_ground_atoms=Integer(low=1),
            max_ground_literals=Integer(low=1),
            chunk_literals=Integer(low=1),
            pll_flips=OneOf(*FLIPS),
        )
        # arrays are kept as tuples: the options stay hashable and comparable
        for name in ("prior_stdev", "prior_mean"):
            value = getattr(self, name)
            if not isinstance(value, str | int | float) and value is not None:
                object.__setattr__(self, name, _numbers(value))

    @property
    def pll_keywords(self) -> dict[str, Any]:
        """The keywords of :meth:`PseudoLikelihood.from_worlds` these options set."""
        return {
            "weighting": self.pll_weighting,
            "flips": self.pll_flips,
            "max_literals": self.max_ground_literals,
            "chunk_literals": self.chunk_literals,
        }

    @property
    def resolved_optimizer(self) -> str:
        """The optimizer to run: ``optimizer``, or the method's default when it is None."""
        return self.optimizer or str(DEFAULTS[self.method]["optimizer"])

    @property
    def resolved_prior_stdev(self) -> float | tuple[float, ...]:
        """The prior's stdev: ``prior_stdev``, or the method's default when it is None."""
        if self.prior_stdev is None:
            return float(DEFAULTS[self.method]["prior_stdev"])
        return self.prior_stdev
