"""Knowledge updating strategies (paper, Table III): how a conflict between the stored
triplet (w1, z1) and a newly trained one (w2, z2) for the same formula is resolved.

    naive          w1 <- w2, z1 <- z2
    conservative   if z2 > z1: w1 <- w2, z1 <- z2
    balanced       if z1 = z2 = 0: w1 <- (w1 + w2) / 2
                   else:           w1 <- (z1 w1 + z2 w2) / (z1 + z2);   z1 <- z1 + z2
    bayes (ours)   train with a Gaussian prior N(w1, s^2 / (1 + z1 / z0)) centred on the
                   old weight, tighter the more evidence it rests on; keep w2, z1 <- z1 + z2
    laplace (ours) online Laplace approximation (assumed density filtering): train with the
                   prior N(w1, 1 / l1), l1 the stored precision; keep w2 and the posterior
                   precision l2 = l1 + (curvature of the step's objective at w2), the
                   diagonal of the Hessian of the negative log posterior; z1 <- z1 + z2
    laplace-full   the same with a full precision matrix per category (the prior
                   N(w1, L1^-1) couples its formulas; a category of 1,414 formulas is a
                   2 M-entry matrix); the triplets keep its diagonal
    online (ours)  OSL-style baseline: a few AdaGrad steps on the new objects' conditional
                   log-likelihood (and the prior N(w1, s^2)) from the stored weights, not
                   a run to the optimum; keep w2, z1 <- z1 + z2

The posterior after t steps is approximated by a product of per-formula Gaussians: with
a step's data D_t, log p(w | D_1..t) ~ log p(D_t | w) - sum_i l_i (w_i - w_i*)^2 / 2, whose
maximiser is the step's trained weight and whose curvature is the next prior's precision.
It equals batch learning when each step's log-likelihood is quadratic with a diagonal
Hessian; on an MLN's it is an approximation that keeps only the knowledge base.

A strategy is a small protocol: :meth:`Strategy.prior` may ask for a per-formula prior
during training, :meth:`Strategy.merge` resolves a conflict and says which side it kept.
Two optional attributes say how a step trains (:func:`training_of`, :func:`curvature_of`):
``training`` -- ``"category"`` (the paper's: each touched category alone), ``"joint"``
(touched categories together, the rest fixed) or ``"online"``; ``curvature`` --
``"none"``, ``"diagonal"`` (the precision a step stores in each trained triplet) or
``"full"`` (and a precision matrix per category).
Register your own with ``STRATEGIES.register(name, instance)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Protocol

from mlncla.registry import Registry

__all__ = [
    "STRATEGIES",
    "Balanced",
    "Bayes",
    "Conservative",
    "Kept",
    "Laplace",
    "Naive",
    "Online",
    "Strategy",
    "Triplet",
    "curvature_of",
    "training_of",
]

TRAINING_MODES = ("category", "joint", "online", "osl")

Kept = Literal["old", "new", "blend"]


@dataclass(frozen=True, slots=True)
class Triplet:
    """A formula's weight w and evidence count z (the formula is the key it is stored by),
    and, for strategies that keep one (``laplace``), the precision of its weight; in the
    ``online`` and ``osl`` training modes, AdaGrad's sum of its squared gradients so far
    (the learner keeps it whatever the strategy decides about the weight)."""

    weight: float
    count: float
    precision: float | None = None
    accumulator: float | None = None


class Strategy(Protocol):
    """How the learner combines what it knows of a formula with what a new step teaches:
    the prior to train the formula's weight with, and the triplet to keep afterwards."""

    @property
    def name(self) -> str:
        """The name the strategy is registered and stored under."""
        ...

    def prior(self, old: Triplet, default_stdev: float) -> tuple[float, float] | None:
        """(mean, stdev) of the prior to train this formula's weight with, or None for the
        learner's default prior."""
        ...

    def merge(self, old: Triplet, new: Triplet) -> tuple[Triplet, Kept]:
        """The triplet to keep, and which side it came from."""
        ...


@dataclass(frozen=True)
class Naive:
    """Keeps the newly trained triplet, forgetting the old one."""

    name: str = "naive"

    def prior(self, old: Triplet, default_stdev: float) -> tuple[float, float] | None:
        """None: the weight is trained with the learner's default prior."""
        return None

    def merge(self, old: Triplet, new: Triplet) -> tuple[Triplet, Kept]:
        """The new triplet, unchanged."""
        return new, "new"


@dataclass(frozen=True)
class Conservative:
    """Keeps whichever triplet has the larger evidence count (the old one on a tie)."""

    name: str = "conservative"

    def prior(self, old: Triplet, default_stdev: float) -> tuple[float, float] | None:
        """None: the weight is trained with the learner's default prior."""
        return None

    def merge(self, old: Triplet, new: Triplet) -> tuple[Triplet, Kept]:
        """The new triplet if its count exceeds the old one's, otherwise the old triplet."""
        if new.count > old.count:
            return new, "new"
        return old, "old"


@dataclass(frozen=True)
class Balanced:
    """Blends the two weights in proportion to their evidence counts, (z1 w1 + z2 w2) / (z1 + z2),
    and adds the counts."""

    name: str = "balanced"

    def prior(self, old: Triplet, default_stdev: float) -> tuple[float, float] | None:
        """None: the weight is trained with the learner's default prior."""
        return None

    def merge(self, old: Triplet, new: Triplet) -> tuple[Triplet, Kept]:
        """The count-weighted mean of the two weights with the summed count (the plain mean when
        both counts are 0)."""
        total = old.count + new.count
        if old.count == 0 and new.count == 0:
            return Triplet((old.weight + new.weight) / 2, 0.0), "blend"
        # (z1 w1 + z2 w2) / (z1 + z2), written as a convex combination so that it stays
        # between w1 and w2 even for tiny (subnormal) counts.
        share = new.count / total
        weight = new.weight if share == 1.0 else old.weight + share * (new.weight - old.weight)
        return Triplet(weight, total), "blend"


@dataclass(frozen=True)
class Bayes:
    """Prior centred on the old weight; its variance shrinks by 1 + z1 / ``count_scale``."""

    name: str = "bayes"
    count_scale: float = 100.0

    def prior(self, old: Triplet, default_stdev: float) -> tuple[float, float] | None:
        """The old weight as mean, and the default stdev shrunk by
        sqrt(1 + z1 / ``count_scale``)."""
        return old.weight, default_stdev / math.sqrt(1.0 + old.count / self.count_scale)

    def merge(self, old: Triplet, new: Triplet) -> tuple[Triplet, Kept]:
        """The newly trained weight with the summed evidence count."""
        return Triplet(new.weight, old.count + new.count), "new"


@dataclass(frozen=True)
class Laplace:
    """Prior N(w1, 1 / l1) from the stored precision; keeps the trained weight and the
    posterior precision (the learner's default prior for a formula without one).

    >>> laplace = Laplace()
    >>> laplace.prior(Triplet(0.5, 10.0, 4.0), 2.0)
    (0.5, 0.5)
    >>> laplace.merge(Triplet(0.5, 10.0, 4.0), Triplet(0.7, 5.0, 6.0))
    (Triplet(weight=0.7, count=15.0, precision=6.0, accumulator=None), 'new')
    """

    name: str = "laplace"
    training: str = "joint"
    curvature: str = "diagonal"

    def prior(self, old: Triplet, default_stdev: float) -> tuple[float, float] | None:
        """The old weight as mean and 1 / sqrt(precision) as stdev, or None (the default prior) when
        no positive precision is stored."""
        if old.precision is None or not old.precision > 0:
            return None
        return old.weight, 1.0 / math.sqrt(old.precision)

    def merge(self, old: Triplet, new: Triplet) -> tuple[Triplet, Kept]:
        """The newly trained weight, the summed evidence count and the new precision (the old one if
        the step computed none)."""
        precision = old.precision if new.precision is None else new.precision
        return Triplet(new.weight, old.count + new.count, precision), "new"


@dataclass(frozen=True)
class Online:
    """The trained weight of an online step (a few AdaGrad steps from the stored weights,
    AdaGrad's sums of squared gradients carried from step to step in the triplets)."""

    name: str = "online"
    training: str = "online"

    def prior(self, old: Triplet, default_stdev: float) -> tuple[float, float] | None:
        """None: online steps start from the stored weights instead of a prior."""
        return None

    def merge(self, old: Triplet, new: Triplet) -> tuple[Triplet, Kept]:
        """The newly trained weight with the summed evidence count."""
        return Triplet(new.weight, old.count + new.count), "new"


def training_of(strategy: Strategy) -> str:
    """The strategy's default training mode (``"category"`` unless it says otherwise)."""
    return str(getattr(strategy, "training", "category"))


def curvature_of(strategy: Strategy) -> str:
    """The curvature a step must compute for the strategy (``"none"`` unless it says)."""
    return str(getattr(strategy, "curvature", "none"))


STRATEGIES: Registry[Strategy] = Registry("knowledge updating strategy")
_BUILT_IN: tuple[Strategy, ...] = (
    Naive(),
    Conservative(),
    Balanced(),
    Bayes(),
    Laplace(),
    Laplace(name="laplace-full", curvature="full"),
    Online(),
)
for _strategy in _BUILT_IN:
    STRATEGIES.register(_strategy.name, _strategy)
