"""Formula templates as grounding jobs: one compiled program per template (or per group of
templates that differ only in their constants, :mod:`mlncla.grounding.skeletons`), and
which formula of the MLN each grounding belongs to."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mlncla.errors import FormulaSizeError
from mlncla.grounding.program import FormulaProgram, compile_formula
from mlncla.grounding.skeletons import SkeletonGroup, skeleton_groups
from mlncla.logic.formula import Formula
from mlncla.model.evidence import Evidence
from mlncla.model.mln import MLN, FormulaTemplate
from mlncla.syntax.printer import format_formula

__all__ = ["TemplateJob", "template_jobs"]


@dataclass(frozen=True)
class TemplateJob:
    """A program and the MLN formula of each of its groundings.

    A grounding's *combination* is ``sum_k plus_strides[k] * binding[plus_positions[k]]``
    over the job's ``+`` variables (or skeleton slots); its formula is
    ``formulas[combination]``, -1 when the combination is no formula (then the grounding
    is dropped). ``template`` is the first template grounded, for messages.
    """

    program: FormulaProgram
    formulas: NDArray[np.int64]
    plus_positions: tuple[int, ...]
    plus_strides: tuple[int, ...]
    hard: bool
    template: int

    @property
    def count(self) -> int:
        """The number of formula slots (``+`` combinations) of the job; -1 entries included."""
        return len(self.formulas)


def _strides(program: FormulaProgram, positions: tuple[int, ...]) -> tuple[int, ...]:
    pool = [program.variable_sizes[p] for p in positions]
    return tuple(int(np.prod(pool[k + 1 :], dtype=np.int64)) for k in range(len(pool)))


def template_jobs(mln: MLN, evidence: Evidence) -> list[TemplateJob]:
    """The grounding jobs of an MLN: one per template, or one per skeleton group of
    templates that differ only in their constants.

    Parameters
    ----------
    mln : MLN
        The model; its formulas must be laid out as ``MLN.with_signature`` expands them.
    evidence : Evidence
        The evidence whose signature and atom index the programs are compiled against.

    Returns
    -------
    list of TemplateJob
        The jobs, in template order (a group's job at its first template).

    Raises
    ------
    FormulaSizeError
        If a formula has too many bindings or literals to ground; the message names the
        formula and where it is written.
    """
    starts = np.concatenate(([0], np.cumsum(mln.template_sizes()))).astype(np.int64)
    grouped = skeleton_groups(mln, evidence.signature)
    in_group = {t: group for group in grouped for t in group.templates}
    jobs = []
    for t_index, template in enumerate(mln.templates):
        group = in_group.get(t_index)
        if group is not None:
            if group.templates[0] == t_index:
                jobs.append(_group_job(group, mln, starts, evidence))
            continue
        program = _compile(template.formula, dict(template.variable_domains), evidence, template)
        positions = tuple(program.variables.index(v) for v in mln.plus_variables[t_index])
        strides = _strides(program, positions)
        count = int(np.prod([program.variable_sizes[p] for p in positions], dtype=np.int64))
        first = int(starts[t_index])
        _check_layout(mln, first, count, int(starts[t_index + 1]) - first, template, evidence)
        formulas = np.arange(first, first + count, dtype=np.int64)
        jobs.append(TemplateJob(program, formulas, positions, strides, template.hard, t_index))
    return jobs


def _compile(
    formula: Formula, domains: dict[str, str], evidence: Evidence, template: FormulaTemplate
) -> FormulaProgram:
    try:
        return compile_formula(formula, domains, evidence.index)
    except FormulaSizeError as error:  # say which formula, and where it is written
        raise FormulaSizeError(
            f"formula '{format_formula(template.formula)}': {error.message}",
            span=template.span,
            hint=error.hint,
        ) from None


def _group_job(
    group: SkeletonGroup, mln: MLN, starts: NDArray[np.int64], evidence: Evidence
) -> TemplateJob:
    """One job for the templates of a skeleton group (each is a single formula)."""
    first = mln.templates[group.templates[0]]
    domains = dict(first.variable_domains) | dict(group.slots)
    program = _compile(group.skeleton, domains, evidence, first)
    positions = tuple(program.variables.index(v) for v, _ in group.slots)
    strides = _strides(program, positions)
    formulas = np.full(
        int(np.prod([program.variable_sizes[p] for p in positions], dtype=np.int64)),
        -1,
        dtype=np.int64,
    )
    signature = evidence.signature
    for t_index, constants in zip(group.templates, group.constants, strict=True):
        combination = 0
        for (_, domain), constant, stride in zip(group.slots, constants, strides, strict=True):
            combination += stride * signature.constant_index(domain)[constant]
        formulas[combination] = starts[t_index]
    return TemplateJob(program, formulas, positions, strides, first.hard, group.templates[0])


def _check_layout(
    mln: MLN, first: int, count: int, size: int, template: FormulaTemplate, evidence: Evidence
) -> None:
    """The template's formulas must be contiguous and in expansion order (as
    ``MLN.with_signature`` makes them); the ends are checked, which catches a reordering."""
    plus = template.plus_variables
    if count != size:
        raise AssertionError("formulas are not laid out as their templates expand")
    if count == 0 or not plus:
        return
    formulas = mln.formulas
    owner = formulas[first].template
    domains = dict(template.variable_domains)
    expected_first = tuple((v, evidence.signature.domain(domains[v]).constants[0]) for v in plus)
    expected_last = tuple((v, evidence.signature.domain(domains[v]).constants[-1]) for v in plus)
    last = formulas[first + count - 1]
    if (
        formulas[first].binding != expected_first
        or last.binding != expected_last
        or last.template != owner
    ):
        raise AssertionError("formulas are not laid out as their templates expand")
