"""``*`` sign expansion (Alchemy): ``*F(x) ^ *G(x)`` stands for every choice of signs.

The four formulas ``F ^ G``, ``!F ^ G``, ``F ^ !G``, ``!F ^ !G`` (the first starred atom
changes fastest), each with the statement's weight. The transformer marks a starred atom by
prefixing its predicate with ``*``, a character no predicate name contains.
"""

from __future__ import annotations

from mlncla.errors import MlnSyntaxError
from mlncla.logic.analysis import atoms
from mlncla.logic.formula import (
    Atom,
    Formula,
    Not,
)
from mlncla.logic.transform import map_children

__all__ = ["MAX_STARRED", "STAR", "expand_signs", "starred_atoms"]

STAR = "*"
MAX_STARRED = 10  # 2**10 formulas from one line


def starred_atoms(formula: Formula) -> tuple[Atom, ...]:
    """The atoms of ``formula`` marked with ``*``, left to right."""
    return tuple(a for a in atoms(formula) if a.predicate.startswith(STAR))


def expand_signs(formula: Formula) -> tuple[Formula, ...]:
    """Every sign combination of the starred atoms (just ``formula`` when there are none).

    Raises
    ------
    MlnSyntaxError
        More than :data:`MAX_STARRED` starred atoms in one formula.
    """
    starred = starred_atoms(formula)
    if not starred:
        return (formula,)
    if len(starred) > MAX_STARRED:
        raise MlnSyntaxError(
            f"{len(starred)} '*' atoms in one formula would expand into "
            f"2**{len(starred)} formulas (at most {MAX_STARRED} '*' atoms)",
            span=starred[MAX_STARRED].span,
            hint="write the formulas out, or split the formula",
        )
    return tuple(_signed(formula, choice) for choice in range(2 ** len(starred)))


def _signed(formula: Formula, choice: int) -> Formula:
    position = 0

    def visit(node: Formula) -> Formula:
        nonlocal position
        match node:
            case Atom(predicate, args, span):
                if not predicate.startswith(STAR):
                    return node
                negate = bool((choice >> position) & 1)
                position += 1
                atom = Atom(predicate[len(STAR) :], args, span)
                return Not(atom) if negate else atom
        # (children are visited left to right: the sign bits follow the text)
        return map_children(node, visit)

    return visit(formula)
