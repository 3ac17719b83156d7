"""Learning layer: sufficient statistics, PLL / CLL objectives, optimizers, priors."""

from mlncla.learning.cll import ConditionalLikelihood
from mlncla.learning.learn import (
    PRIOR_MEANS,
    LearnedWeight,
    LearningResult,
    add_unit_clauses,
    learn_weights,
)
from mlncla.learning.optimizers import OPTIMIZERS, OptimizerOptions, OptimizerResult
from mlncla.learning.pll import PseudoLikelihood

__all__ = [
    "OPTIMIZERS",
    "PRIOR_MEANS",
    "ConditionalLikelihood",
    "LearnedWeight",
    "LearningResult",
    "OptimizerOptions",
    "OptimizerResult",
    "PseudoLikelihood",
    "add_unit_clauses",
    "learn_weights",
]
