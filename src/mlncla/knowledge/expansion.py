"""Expanding a Knowledge List's templates into an MLN, remembered between calls."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

from mlncla.model.mln import MLN, FormulaTemplate
from mlncla.model.signature import Signature
from mlncla.syntax.printer import format_formula

__all__ = ["FormulaKey", "expansion", "template_text"]

# a formula: its template's text and the constants its "+" variables were expanded with
FormulaKey = tuple[str, tuple[tuple[str, str], ...]]


def template_text(template: FormulaTemplate) -> str:
    """The canonical text of a template (hard ones end in '.'): the first part of its
    formulas' keys."""
    return format_formula(template.formula) + ("." if template.hard else "")


@dataclass(frozen=True)
class _Expansion:
    """What an expansion depends on (the template texts and the constants their ``+``
    variables range over), with the objects to expand, which take no part in the
    cache key (hashing a signature of every object seen would cost more than it saves)."""

    texts: tuple[str, ...]
    pools: tuple[tuple[str, ...], ...]
    templates: tuple[FormulaTemplate, ...] = field(compare=False)
    signature: Signature = field(compare=False)


@lru_cache(maxsize=64)
def _expand(request: _Expansion) -> tuple[MLN, list[FormulaKey]]:
    mln = MLN.from_templates(request.signature, list(request.templates))
    return mln, [(request.texts[f.template], f.binding) for f in mln.formulas]


def expansion(
    templates: tuple[FormulaTemplate, ...], signature: Signature
) -> tuple[MLN, list[FormulaKey]]:
    """``MLN.from_templates``, remembered: expanding the 1,414 affordance formulas costs
    tens of milliseconds, and a learning step needs the same expansion several times."""
    texts = tuple(template_text(t) for t in templates)
    pools: list[tuple[str, ...]] = []
    for template in templates:
        domains = dict(template.variable_domains)
        pools.extend(signature.domain(domains[v]).constants for v in template.plus_variables)
    mln, keys = _expand(_Expansion(texts, tuple(pools), templates, signature))
    return mln.with_signature(signature), list(keys)
