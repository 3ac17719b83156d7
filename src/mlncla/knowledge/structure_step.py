"""A step that brings nothing unknown learns structure (paper: the known fraction reaches
``structure_threshold``): the touched categories' clauses are searched on its evidence."""

from __future__ import annotations

from collections.abc import Sequence

from mlncla.knowledge.config import LearnerConfig
from mlncla.knowledge.counts import evidence_counts
from mlncla.knowledge.elements import working_signature
from mlncla.knowledge.knowledge_list import FormulaKey, KnowledgeList, template_text
from mlncla.knowledge.strategies import Strategy, Triplet
from mlncla.model.evidence import Database
from mlncla.model.mln import MLN
from mlncla.syntax.printer import format_formula

__all__ = ["structure_step"]


def structure_step(
    knowledge: KnowledgeList,
    touched: Sequence[int],
    databases: Sequence[Database],
    config: LearnerConfig,
    strategy: Strategy,
) -> tuple[KnowledgeList, dict[FormulaKey, Triplet], tuple[str, ...]]:
    """Merge the touched categories' MLNs, learn structure on the new evidence, and bring
    the learned clauses (new categories if need be) and weights back."""
    from mlncla.structure import learn_structure

    templates = [t for i in touched for t in knowledge.category(i).templates]
    signature = working_signature(knowledge.signature, templates)
    mln, keys = knowledge.to_mln(touched, signature=signature)
    predicates = sorted({p for i in touched for p in knowledge.category(i).predicates()})
    budget = config.structure_max_scored or None
    result = learn_structure(mln, databases, predicates=predicates, max_scored=budget)
    learned = result.mln
    new_templates = list(learned.templates[len(mln.templates) :])
    grown = knowledge.with_templates(new_templates, strategy) if new_templates else knowledge
    # The learned MLN keeps the given formulas first, in order (unit clauses included).
    learned_keys = [*keys, *_keys_of(learned)[len(keys) :]]
    counts = evidence_counts(learned, databases, config.count_mode)
    trained = {
        key: Triplet(float(w), float(z))
        for key, w, z, hard in zip(learned_keys, learned.weights, counts, learned.hard, strict=True)
        if not hard
    }
    return grown, trained, tuple(format_formula(t.formula) for t in new_templates)


def _keys_of(mln: MLN) -> list[FormulaKey]:
    texts = [template_text(t) for t in mln.templates]
    return [(texts[f.template], f.binding) for f in mln.formulas]
