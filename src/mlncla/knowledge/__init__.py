"""Knowledge layer: MLN-CLA's Knowledge Lists and Categories, strategies, the learner."""

from mlncla.knowledge.config import PRIOR_MEANS, LearnerConfig
from mlncla.knowledge.counts import COUNT_MODES, evidence_counts
from mlncla.knowledge.cumulative import CumulativeLearner
from mlncla.knowledge.functional import declare_functional, functional_arguments
from mlncla.knowledge.knowledge_list import (
    FormulaKey,
    KnowledgeCategory,
    KnowledgeList,
    PrecisionMatrix,
    domain_set,
    template_text,
)
from mlncla.knowledge.learner import TRAINING_MODES, learning_step
from mlncla.knowledge.report import FormulaChange, StepReport
from mlncla.knowledge.strategies import STRATEGIES, Strategy, Triplet

__all__ = [
    "COUNT_MODES",
    "PRIOR_MEANS",
    "STRATEGIES",
    "TRAINING_MODES",
    "CumulativeLearner",
    "FormulaChange",
    "FormulaKey",
    "KnowledgeCategory",
    "KnowledgeList",
    "LearnerConfig",
    "PrecisionMatrix",
    "StepReport",
    "Strategy",
    "Triplet",
    "declare_functional",
    "domain_set",
    "evidence_counts",
    "functional_arguments",
    "learning_step",
    "template_text",
]
