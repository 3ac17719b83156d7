"""Formula templates as grounding jobs: one compiled program per template, and where the
template's ``+`` expansion puts each grounding's formula in the MLN."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mlncla.grounding.program import FormulaProgram, compile_formula
from mlncla.model.evidence import Evidence
from mlncla.model.mln import MLN

__all__ = ["TemplateJob", "template_jobs"]


@dataclass(frozen=True)
class TemplateJob:
    """A template and where its formulas sit in the MLN.

    ``mln.with_signature`` lays a template's formulas out contiguously, row-major over the
    ``+`` variables' domains, so the formula of a binding is
    ``first + sum_k plus_strides[k] * binding[plus_positions[k]]``.
    """

    program: FormulaProgram
    first: int
    count: int
    plus_positions: tuple[int, ...]
    plus_strides: tuple[int, ...]
    hard: bool


def template_jobs(mln: MLN, evidence: Evidence) -> list[TemplateJob]:
    jobs = []
    first = 0
    sizes = mln.template_sizes()
    for t_index, template in enumerate(mln.templates):
        program = compile_formula(template.formula, dict(template.variable_domains), evidence.index)
        positions = tuple(program.variables.index(v) for v in template.plus_variables)
        pool = [program.variable_sizes[p] for p in positions]
        strides = [int(np.prod(pool[k + 1 :], dtype=np.int64)) for k in range(len(pool))]
        count = int(np.prod(pool, dtype=np.int64))
        _check_layout(mln, first, count, sizes[t_index], template.plus_variables, evidence)
        jobs.append(TemplateJob(program, first, count, positions, tuple(strides), template.hard))
        first += count
    return jobs


def _check_layout(
    mln: MLN, first: int, count: int, size: int, plus: tuple[str, ...], evidence: Evidence
) -> None:
    """The template's formulas must be contiguous and in expansion order (as
    ``MLN.with_signature`` makes them); the ends are checked, which catches a reordering."""
    if count != size:
        raise AssertionError("formulas are not laid out as their templates expand")
    if count == 0 or not plus:
        return
    formulas = mln.formulas
    template = formulas[first].template
    domains = dict(mln.templates[template].variable_domains)
    expected_first = tuple((v, evidence.signature.domain(domains[v]).constants[0]) for v in plus)
    expected_last = tuple((v, evidence.signature.domain(domains[v]).constants[-1]) for v in plus)
    last = formulas[first + count - 1]
    if (
        formulas[first].binding != expected_first
        or last.binding != expected_last
        or last.template != template
    ):
        raise AssertionError("formulas are not laid out as their templates expand")
