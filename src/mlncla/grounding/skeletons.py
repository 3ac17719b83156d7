"""Formulas that differ only in their constants, grounded as one.

A learned model is written one formula per line, as Alchemy writes it:
``IsA(o, Animal) => HasAffordance(o, Ride)`` and 1,413 more lines like it. Each distinct
constant becomes a *slot* variable (the same constant twice, the same slot), which gives
the formula's *skeleton*: ``IsA(o, $0) => HasAffordance(o, $1)``. Formulas with the same
skeleton are grounded by one program over the product of their slots' domains, like a
``+`` template; a product combination that is not one of the formulas is dropped.

Grounding a combination of slots gives exactly the ground clauses of the formula with
those constants: the slot pattern keeps which constants are equal, so simplifications
(a literal twice, ``P(A) v !P(A)``) are the same on the skeleton as on each formula, and
the combinations that would differ (two slots of one domain on the same constant) are
exactly those that are no formula of the group.
"""

from __future__ import annotations

from dataclasses import dataclass

from mlncla.logic.formula import (
    Atom,
    Constant,
    Equals,
    Formula,
    Term,
    Variable,
)
from mlncla.logic.transform import map_children
from mlncla.model.mln import MLN
from mlncla.model.signature import Signature
from mlncla.model.skeletons import skeleton_shapes

__all__ = ["SkeletonGroup", "skeleton_groups"]

# Groups covering less than this share of their slots' product are grounded one formula
# at a time: the product would be mostly combinations that are no formula.
MIN_COVERAGE = 0.5


@dataclass(frozen=True)
class SkeletonGroup:
    """Templates with one skeleton: ``constants[k]`` fills the slots of ``templates[k]``."""

    skeleton: Formula
    slots: tuple[tuple[str, str], ...]  # (slot variable, domain), in order of appearance
    templates: tuple[int, ...]
    constants: tuple[tuple[str, ...], ...]


def _skeleton(
    formula: Formula, signature: Signature
) -> tuple[Formula, tuple[tuple[str, str], ...], tuple[str, ...]]:
    """The formula with its constants replaced by slot variables, the slots, and the
    constant in each slot.

    Raises
    ------
    LookupError
        For what the skeleton does not cover (a constant in an equality: its domain is
        not fixed by a predicate).
    """
    slots: dict[tuple[str, str], str] = {}

    def slot(term: Term, domain: str) -> Term:
        if isinstance(term, Variable):
            return term
        key = (term.name, domain)
        if key not in slots:
            slots[key] = f"${len(slots)}"  # '$' cannot start a variable in a model file
        return Variable(slots[key])

    def visit(node: Formula) -> Formula:
        if type(node) is Atom:  # most nodes, first (a class pattern costs more)
            domains = signature.predicate(node.predicate).domains
            return Atom(node.predicate, tuple(map(slot, node.args, domains)), node.span)
        if isinstance(node, Equals):
            if isinstance(node.left, Constant) or isinstance(node.right, Constant):
                raise LookupError("a constant in an equality")
            return node
        return map_children(node, visit)

    skeleton = visit(formula)
    return (
        skeleton,
        tuple((variable, domain) for (_, domain), variable in slots.items()),
        tuple(name for name, _ in slots),
    )


def skeleton_groups(mln: MLN, signature: Signature) -> list[SkeletonGroup]:
    """Groups of at least two templates (without ``+`` variables) sharing a skeleton and
    covering at least half of their slots' product; every other template is left out."""
    if signature.predicates is mln.signature.predicates or (
        signature.predicates == mln.signature.predicates
    ):
        shapes = mln.skeleton_shapes  # found once per model
    else:
        shapes = skeleton_shapes(
            [(t.formula, t.hard, t.variable_domains) for t in mln.templates],
            mln.plus_variables,
            signature,
        )
    groups = []
    for slot_domains, templates, constants in shapes:
        product = 1
        for domain in slot_domains:
            product *= len(signature.domain(domain))
        if len(templates) < MIN_COVERAGE * product:
            continue
        # The skeleton itself, as a formula, only for the groups kept (from the first
        # member: the others have the same one).
        skeleton, slots, _ = _skeleton(mln.templates[templates[0]].formula, signature)
        groups.append(SkeletonGroup(skeleton, slots, templates, constants))
    return groups
