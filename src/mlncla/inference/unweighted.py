"""Inference refuses formulas that have no weight, as Alchemy refuses such a file.

A soft formula written without a weight (``Smokes(x) => Cancer(x)``) is a formula whose
weight is to be *learned*; inferring with it silently takes w = 0, which drops the formula
from the distribution and answers a question the model does not yet ask. A formula counts
as unweighted when its template was written without one and the model's weights were
never set (:attr:`~mlncla.model.mln.MLN.weights_given`: a learned model, or one from a
knowledge base, has a weight for every formula, 0 included). Passing ``weights=`` to
inference, or ``unweighted_as_zero``, takes the weights as they are.
"""

from __future__ import annotations

from mlncla.errors import InferenceError
from mlncla.model.mln import MLN
from mlncla.syntax.printer import format_formula

__all__ = ["UnweightedFormulaError", "check_weighted", "unweighted_templates"]


class UnweightedFormulaError(InferenceError):
    """Inference on a model with a soft formula that has no weight."""


def unweighted_templates(mln: MLN) -> list[int]:
    """Indices of the soft templates written without a weight (none once the model's
    weights were set).

    >>> from mlncla.syntax import parse_mln
    >>> mln = parse_mln("P(x)\\nQ(x)\\n1 P(x)\\nP(x) => Q(x)\\nQ(x).")
    >>> unweighted_templates(mln), unweighted_templates(mln.with_weights(mln.weights))
    ([1], [])
    """
    if mln.weights_given:
        return []
    return [
        t
        for t, template in enumerate(mln.templates)
        if template.weight is None and not template.hard
    ]


def check_weighted(mln: MLN) -> None:
    """Raise :class:`UnweightedFormulaError` naming the first formula without a weight.

    Raises
    ------
    UnweightedFormulaError
        A soft formula has no weight (see the module text); the message names it, its
        place in the model file, and how many others lack one.
    """
    missing = unweighted_templates(mln)
    if not missing:
        return
    template = mln.templates[missing[0]]
    others = len(missing) - 1
    more = f" (and {others} other formula{'s' if others > 1 else ''})" if others else ""
    raise UnweightedFormulaError(
        f"formula '{format_formula(template.formula)}' has no weight{more}; inference needs "
        "the weight of every soft formula",
        span=template.span,
        hint="give it a weight (or learn the weights first: mlncla learn), or pass "
        "--unweighted-as-zero (InferenceOptions(unweighted_as_zero=True)) to infer with "
        "weight 0",
    )
