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

from collections.abc import Callable
from dataclasses import dataclass

from mlncla.logic.formula import (
    And,
    Atom,
    Constant,
    Equals,
    Exists,
    Forall,
    Formula,
    Iff,
    Implies,
    Not,
    Or,
    Term,
    Variable,
)
from mlncla.logic.transform import map_children
from mlncla.model.mln import MLN
from mlncla.model.signature import Signature

__all__ = ["SkeletonGroup", "skeleton_groups"]

# tokens, slot domains, hard, variable domains
_Key = tuple[tuple[object, ...], tuple[str, ...], bool, tuple[tuple[str, str], ...]]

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


def _shape(
    formula: Formula, domains_of: Callable[[str], tuple[str, ...]]
) -> tuple[tuple[object, ...], tuple[str, ...], tuple[str, ...]]:
    """The formula's skeleton as a flat tuple of tokens (equal for two formulas exactly
    when their skeletons are equal), the domain of each slot and the constant in it.

    Grouping compares these tuples: hashed and compared in C, where a skeleton would be
    hashed and compared node by node through the dataclasses' Python methods (two thirds
    of the grouping's time for a learned model). Node kinds are written before their
    children and n-ary nodes with their count, so the token sequence is a prefix code of
    the tree.

    Raises
    ------
    LookupError
        As :func:`_skeleton`: a constant in an equality (or an undeclared predicate).
    TypeError
        For a node kind the walk does not know.
    """
    tokens: list[object] = []
    slots: dict[tuple[str, str], int] = {}

    def term(item: Term, domain: str) -> None:
        if isinstance(item, Variable):
            tokens.append(("+", item.name) if item.plus else item.name)
            return
        key = (item.name, domain)
        slot = slots.get(key)
        if slot is None:
            slot = slots[key] = len(slots)
        tokens.append(slot)

    def visit(node: Formula) -> None:
        tokens.append(type(node))
        if isinstance(node, Atom):  # most nodes, first
            tokens.append(node.predicate)
            tokens.append(len(node.args))
            for item, domain in zip(node.args, domains_of(node.predicate), strict=False):
                term(item, domain)
        elif isinstance(node, Implies):
            visit(node.antecedent)
            visit(node.consequent)
        elif isinstance(node, Not):
            visit(node.operand)
        elif isinstance(node, (And, Or)):
            tokens.append(len(node.operands))
            for operand in node.operands:
                visit(operand)
        elif isinstance(node, Iff):
            visit(node.left)
            visit(node.right)
        elif isinstance(node, (Exists, Forall)):
            tokens.append(node.variables)
            visit(node.body)
        elif isinstance(node, Equals):
            if isinstance(node.left, Constant) or isinstance(node.right, Constant):
                raise LookupError("a constant in an equality")
            for side in (node.left, node.right):
                tokens.append(("+", side.name) if side.plus else side.name)
        else:
            raise TypeError(f"not a formula: {node!r}")

    visit(formula)
    return tuple(tokens), tuple(domain for _, domain in slots), tuple(name for name, _ in slots)


def skeleton_groups(mln: MLN, signature: Signature) -> list[SkeletonGroup]:
    """Groups of at least two templates (without ``+`` variables) sharing a skeleton and
    covering at least half of their slots' product; every other template is left out."""
    domains: dict[str, tuple[str, ...]] = {}

    def domains_of(predicate: str) -> tuple[str, ...]:
        found = domains.get(predicate)
        if found is None:
            found = domains[predicate] = signature.predicate(predicate).domains
        return found

    shapes: dict[_Key, list[tuple[int, tuple[str, ...]]]] = {}
    for index, (template, plus) in enumerate(zip(mln.templates, mln.plus_variables, strict=True)):
        if plus:
            continue
        try:
            tokens, slot_domains, constants = _shape(template.formula, domains_of)
        except (LookupError, TypeError):  # TypeError: a node kind the walk does not know
            continue
        if not slot_domains:
            continue
        key: _Key = (tokens, slot_domains, template.hard, template.variable_domains)
        listed = shapes.get(key)
        if listed is None:
            listed = shapes[key] = []
        listed.append((index, constants))
    groups = []
    for (_, slot_domains, _, _), listed in shapes.items():
        # A formula written twice is two formulas of one combination: the repeats are
        # grounded on their own.
        members, seen = [], set()
        for index, constants in listed:
            if constants not in seen:
                seen.add(constants)
                members.append((index, constants))
        product = 1
        for domain in slot_domains:
            product *= len(signature.domain(domain))
        if len(members) < 2 or len(members) < MIN_COVERAGE * product:
            continue
        # The skeleton itself, as a formula, only for the groups kept (from the first
        # member: the others have the same one).
        skeleton, slots, _ = _skeleton(mln.templates[members[0][0]].formula, signature)
        groups.append(
            SkeletonGroup(
                skeleton,
                slots,
                tuple(i for i, _ in members),
                tuple(c for _, c in members),
            )
        )
    return groups
