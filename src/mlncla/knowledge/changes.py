"""What a step did to each formula: the rows of a :class:`~mlncla.knowledge.report.StepReport`."""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

from mlncla.knowledge.knowledge_list import FormulaKey, KnowledgeList
from mlncla.knowledge.report import FormulaChange
from mlncla.knowledge.strategies import Triplet
from mlncla.logic.formula import Formula
from mlncla.syntax.printer import format_formula

__all__ = ["formula_changes"]


@lru_cache(maxsize=200_000)
def _formula_text(formula: Formula) -> str:
    """Printed formula, remembered (reports print every formula of every step)."""
    return format_formula(formula)


def formula_changes(
    before: KnowledgeList,
    after: KnowledgeList,
    touched: Sequence[int],
    trained: dict[FormulaKey, Triplet],
    decisions: dict[FormulaKey, str],
) -> tuple[FormulaChange, ...]:
    """One row per formula of a category the step touched or grew: its weight and count
    before, as trained and after the merge, and what the strategy kept."""
    old = {k: t for c in before.categories for k, t in c.triplets.items()}
    rows = []
    for category in after.categories:
        if category.index not in touched and all(k in old for k in category.triplets):
            continue
        mln, keys = after.to_mln([category.index])
        for key, formula in zip(keys, mln.formulas, strict=True):
            current = category.triplets.get(key)
            if current is None:
                continue
            previous = old.get(key)
            new = trained.get(key)
            kept = decisions.get(key, "untrained" if previous is not None else "added")
            rows.append(
                FormulaChange(
                    formula=_formula_text(formula.formula),
                    category=category.index,
                    weight_before=None if previous is None else previous.weight,
                    count_before=None if previous is None else previous.count,
                    weight_trained=None if new is None else new.weight,
                    count_step=None if new is None else new.count,
                    weight_after=current.weight,
                    count_after=current.count,
                    kept=kept,
                )
            )
    return tuple(rows)
