"""Exact evaluation of formula groundings against the evidence, a chunk at a time.

For a chunk of bindings, every literal is grounded with one index expression and looked up
in the evidence. A clause is *satisfied* when a literal is true (or it holds an unknown atom
with both signs: a tautology), *open* when it is not satisfied but has unknown literals,
and *false* otherwise. A grounding with a false clause is false (an error if the formula is
hard), one with all clauses satisfied is true, the rest are kept as factors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mlncla.errors import HardConstraintError
from mlncla.grounding.program import AtomLiteral, FormulaProgram
from mlncla.model.evidence import Evidence
from mlncla.model.mln import MLN
from mlncla.syntax.printer import format_formula

__all__ = ["Evaluation", "Layout", "evaluate", "hard_violation", "layout"]


@dataclass(frozen=True)
class Layout:
    """Static facts about a program's literals, computed once per template."""

    clause_of: NDArray[np.int64]
    clause_starts: NDArray[np.int64]
    is_atom: NDArray[np.bool_]
    positive: NDArray[np.bool_]
    # literal pairs in one clause on one predicate: they may hit the same ground atom
    pairs: tuple[tuple[int, int], ...]


def layout(program: FormulaProgram) -> Layout:
    """Precompute the literal layout of ``program``: clause of each literal, clause starts,
    which literals are atoms, their signs, and the literal pairs on one predicate in one
    clause (which may ground to the same atom).
    """
    literals = [lit for clause in program.clauses for lit in clause]
    lengths = [len(c) for c in program.clauses]
    clause_of = np.repeat(np.arange(len(lengths)), lengths).astype(np.int64)
    pairs = tuple(
        (a, b)
        for a in range(len(literals))
        for b in range(a + 1, len(literals))
        if clause_of[a] == clause_of[b]
        and isinstance(literals[a], AtomLiteral)
        and isinstance(literals[b], AtomLiteral)
        and literals[a].predicate == literals[b].predicate  # type: ignore[union-attr]
    )
    return Layout(
        clause_of=clause_of,
        clause_starts=np.concatenate(([0], np.cumsum(lengths)[:-1])).astype(np.int64),
        is_atom=np.array([isinstance(lit, AtomLiteral) for lit in literals], dtype=bool),
        positive=np.array([lit.positive for lit in literals], dtype=bool),
        pairs=pairs,
    )


@dataclass(frozen=True)
class Evaluation:
    """Per binding row: ground atom of each literal (-1 for equalities), which literals
    are unknown (duplicates of an earlier literal of the clause cleared), and per clause
    whether it is satisfied or open."""

    atoms: NDArray[np.int64]
    unknown: NDArray[np.bool_]
    clause_sat: NDArray[np.bool_]
    clause_open: NDArray[np.bool_]

    @property
    def factor_false(self) -> NDArray[np.bool_]:
        """Per binding row, whether the grounding is false given the evidence: some clause is
        neither satisfied nor open.
        """
        return np.asarray((~self.clause_sat & ~self.clause_open).any(axis=1), dtype=np.bool_)


def evaluate(
    program: FormulaProgram,
    plan: Layout,
    binding: tuple[NDArray[np.int64], ...],
    values: NDArray[np.int8],
) -> Evaluation:
    """Evaluate all clauses of ``program`` for a chunk of bindings (one array per variable)."""
    atoms = program.literal_atoms(binding)
    state = np.where(plan.is_atom, values[np.maximum(atoms, 0)], -1).astype(np.int8)
    lit_true = np.where(
        plan.is_atom,
        state == plan.positive.astype(np.int8),
        program.equality_values(binding),
    )
    unknown = plan.is_atom & (state == -1)
    clause_sat = np.logical_or.reduceat(lit_true, plan.clause_starts, axis=1)
    for a, b in plan.pairs:
        same = atoms[:, a] == atoms[:, b]
        if plan.positive[a] == plan.positive[b]:
            unknown[:, b] &= ~same
        else:
            clause_sat[:, plan.clause_of[a]] |= same & unknown[:, a]
    clause_open = ~clause_sat & np.logical_or.reduceat(unknown, plan.clause_starts, axis=1)
    return Evaluation(atoms, unknown, clause_sat, clause_open)


def hard_violation(
    mln: MLN, formula_index: int, atom_row: NDArray[np.int64], evidence: Evidence
) -> HardConstraintError:
    """The error for evidence that makes a grounding of a hard formula false."""
    formula = mln.formulas[formula_index]
    template = mln.templates[formula.template]
    shown = []
    for atom_id in sorted({int(a) for a in atom_row if a >= 0}):
        name = evidence.index.format_atom(atom_id)
        shown.append(name if evidence.values[atom_id] == 1 else f"!{name}")
    return HardConstraintError(
        f"evidence violates the hard formula '{format_formula(formula.formula)}': "
        f"{', '.join(shown)}",
        span=template.span,
        hint="fix the evidence, or make the formula soft by giving it a weight",
    )
