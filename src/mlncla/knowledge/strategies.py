"""Knowledge updating strategies (paper, Table III): how a conflict between the stored
triplet (w1, z1) and a newly trained one (w2, z2) for the same formula is resolved.

    naive          w1 <- w2, z1 <- z2
    conservative   if z2 > z1: w1 <- w2, z1 <- z2
    balanced       if z1 = z2 = 0: w1 <- (w1 + w2) / 2
                   else:           w1 <- (z1 w1 + z2 w2) / (z1 + z2);   z1 <- z1 + z2
    bayes (ours)   train with a Gaussian prior N(w1, s^2 / (1 + z1 / z0)) centred on the
                   old weight, tighter the more evidence it rests on; keep w2, z1 <- z1 + z2

A strategy is a small protocol: :meth:`Strategy.prior` may ask for a per-formula prior
during training, :meth:`Strategy.merge` resolves a conflict and says which side it kept.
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
    "Naive",
    "Strategy",
    "Triplet",
]

Kept = Literal["old", "new", "blend"]


@dataclass(frozen=True, slots=True)
class Triplet:
    """A formula's weight w and evidence count z (the formula is the key it is stored by)."""

    weight: float
    count: float


class Strategy(Protocol):
    @property
    def name(self) -> str: ...

    def prior(self, old: Triplet, default_stdev: float) -> tuple[float, float] | None:
        """(mean, stdev) of the prior to train this formula's weight with, or None for the
        learner's default prior."""
        ...

    def merge(self, old: Triplet, new: Triplet) -> tuple[Triplet, Kept]:
        """The triplet to keep, and which side it came from."""
        ...


@dataclass(frozen=True)
class Naive:
    name: str = "naive"

    def prior(self, old: Triplet, default_stdev: float) -> tuple[float, float] | None:
        return None

    def merge(self, old: Triplet, new: Triplet) -> tuple[Triplet, Kept]:
        return new, "new"


@dataclass(frozen=True)
class Conservative:
    name: str = "conservative"

    def prior(self, old: Triplet, default_stdev: float) -> tuple[float, float] | None:
        return None

    def merge(self, old: Triplet, new: Triplet) -> tuple[Triplet, Kept]:
        if new.count > old.count:
            return new, "new"
        return old, "old"


@dataclass(frozen=True)
class Balanced:
    name: str = "balanced"

    def prior(self, old: Triplet, default_stdev: float) -> tuple[float, float] | None:
        return None

    def merge(self, old: Triplet, new: Triplet) -> tuple[Triplet, Kept]:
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
        return old.weight, default_stdev / math.sqrt(1.0 + old.count / self.count_scale)

    def merge(self, old: Triplet, new: Triplet) -> tuple[Triplet, Kept]:
        return Triplet(new.weight, old.count + new.count), "new"


STRATEGIES: Registry[Strategy] = Registry("knowledge updating strategy")
_BUILT_IN: tuple[Strategy, ...] = (Naive(), Conservative(), Balanced(), Bayes())
for _strategy in _BUILT_IN:
    STRATEGIES.register(_strategy.name, _strategy)
