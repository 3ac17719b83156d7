"""Which exact solver takes which component, and why (the ``auto``, ``exact`` and ``map`` paths).

A component of at most ``exact_max_atoms`` unknown atoms is enumerated
(:mod:`mlncla.inference.exact`, vectorised over components of the same size). A larger one
is eliminated (:mod:`mlncla.inference.elimination`) when its min-fill order needs no table
above ``exact_max_table`` entries; what is left goes to the samplers (``auto``), to
MaxWalkSAT (``map``), or is an error (``exact``). Each decision is one line of
:attr:`ExactPart.reasons`, shown in the diagnostics.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from mlncla.errors import HardConstraintError, InferenceError
from mlncla.grounding import Components, GroundNetwork
from mlncla.inference.exact import solve_exact
from mlncla.inference.subnetwork import LocalNetwork, select_components
from mlncla.syntax.printer import format_formula

if TYPE_CHECKING:  # elimination is imported where a component needs it
    from mlncla.inference.elimination import EliminationSolution

__all__ = ["ExactPart", "solve_exact_part"]


@dataclass(frozen=True, eq=False)
class ExactPart:
    """The components solved exactly: their variables' answers and how they were found.

    ``solved`` is per needed component; ``variables`` (global variable indices),
    ``marginals`` and ``map_state`` per solved variable. ``largest_table`` and
    ``treewidth`` are the largest over eliminated components (0 and -1 if none);
    ``needed_table`` the least table any component left unsolved would need (0 if none, or
    if elimination is off); when only the tables' total is over the budget, that total.
    """

    solved: NDArray[np.bool_]
    variables: NDArray[np.int64]
    marginals: NDArray[np.float64]
    map_state: NDArray[np.int8]
    enumerated: int
    eliminated: int
    largest_table: int
    treewidth: int
    needed_table: int
    reasons: tuple[str, ...]


def solve_exact_part(
    network: GroundNetwork,
    components: Components,
    needed: NDArray[np.int64],
    weights: NDArray[np.float64],
    *,
    method: str,
    exact_max_atoms: int,
    exact_max_table: int,
) -> ExactPart:
    """Enumerate or eliminate the components ``needed`` (global ids) that ``method``
    solves exactly.

    Raises
    ------
    HardConstraintError
        The hard formulas of a solved component cannot all hold.
    InferenceError
        ``method="exact"`` and a component fits neither solver.
    """
    sizes = components.sizes[needed]
    solved = np.zeros(len(needed), dtype=bool)
    if method not in ("auto", "exact", "map"):
        return ExactPart(solved, *_no_answers(), 0, 0, 0, -1, 0, ())
    enumerate_mask = sizes <= exact_max_atoms
    parts: list[tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.int8]]] = []
    reasons = []
    if enumerate_mask.any():
        local = select_components(network, components, needed[enumerate_mask], weights)
        solution = solve_exact(local)
        if not solution.feasible.all():
            raise _infeasible(network, local, solution.feasible)
        parts.append((local.variables, solution.marginals, solution.map_state))
        solved |= enumerate_mask
        reasons.append(
            f"enumeration: {int(enumerate_mask.sum()):,} components of at most "
            f"{exact_max_atoms} unknown atoms"
        )
    rest = np.flatnonzero(~enumerate_mask)
    largest, treewidth, needed_table = 0, -1, 0
    if len(rest):
        left = np.ones(len(rest), dtype=bool)
        why = f"elimination is off (exact_max_table={exact_max_table})"
        if exact_max_table > 0:
            local = select_components(network, components, needed[rest], weights)
            from mlncla.inference.elimination import solve_elimination

            result = solve_elimination(local, exact_max_table, map_state=method == "map")
            if not result.feasible.all():
                raise _infeasible(network, local, result.feasible)
            keep = result.solved[local.component]
            parts.append((local.variables[keep], result.marginals[keep], result.map_state[keep]))
            solved[rest[result.solved]] = True
            if result.solved.any():
                largest = int(result.largest_table[result.solved].max())
                treewidth = int(result.treewidth[result.solved].max())
                reasons.append(
                    f"elimination: {int(result.solved.sum()):,} components of more than "
                    f"{exact_max_atoms} unknown atoms (largest table {largest:,} entries, "
                    f"treewidth {treewidth})"
                )
            left = ~result.solved
            if left.any():
                needed_table, why = _why_not(result, left, exact_max_table)
        if left.any():
            if method == "exact":
                worst = int(sizes[rest[left]].max())
                raise InferenceError(
                    f"a component has {worst} unknown atoms, too many to enumerate "
                    f"(exact_max_atoms={exact_max_atoms}), and {why}",
                    hint="use method='auto' or 'mcsat', or raise exact_max_table "
                    "(or exact_max_atoms, at most 30)",
                )
            solver = "maxwalksat" if method == "map" else "sampling"
            reasons.append(f"{solver}: {int(left.sum()):,} components, as {why}")
    variables, marginals, map_state = (
        (np.concatenate(a) for a in zip(*parts, strict=True)) if parts else _no_answers()
    )
    return ExactPart(
        solved=solved,
        variables=np.asarray(variables, dtype=np.int64),
        marginals=np.asarray(marginals, dtype=np.float64),
        map_state=np.asarray(map_state, dtype=np.int8),
        enumerated=int(enumerate_mask.sum()),
        eliminated=int(solved.sum() - enumerate_mask.sum()),
        largest_table=largest,
        treewidth=treewidth,
        needed_table=needed_table,
        reasons=tuple(reasons),
    )


def _why_not(
    result: EliminationSolution, left: NDArray[np.bool_], exact_max_table: int
) -> tuple[int, str]:
    """The least table the unsolved components need, and why they were not eliminated."""
    from mlncla.inference.elimination import TOTAL_TABLES

    tables = result.largest_table[left]
    too_big = tables > exact_max_table
    if too_big.any():
        needed = int(tables[too_big].min())
        return needed, (
            f"their elimination needs a table of at least {needed:,} entries "
            f"(exact_max_table={exact_max_table:,})"
        )
    total = int(result.total_table[left].min())
    return total, (
        f"their elimination needs tables of {total:,} entries in all (more than "
        f"{TOTAL_TABLES} x exact_max_table={exact_max_table:,})"
    )


def _no_answers() -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.int8]]:
    return np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int8)


def _infeasible(
    network: GroundNetwork, local: LocalNetwork, feasible: NDArray[np.bool_]
) -> HardConstraintError:
    bad = np.flatnonzero(~feasible)
    factors = local.factors[np.isin(local.factor_component, bad) & local.factor_hard]
    formulas = sorted({int(network.factor_formula[f]) for f in factors})
    shown = ", ".join(f"'{format_formula(network.mln.formulas[i].formula)}'" for i in formulas[:3])
    return HardConstraintError(
        f"the hard formulas cannot all be true given the evidence ({shown})",
        hint="check the hard formulas and exactly-one blocks against the evidence",
    )
