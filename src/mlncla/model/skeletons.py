"""Formulas that differ only in their constants, found once per model.

A learned model is written one formula per line: ``IsA(o, Animal) => HasAffordance(o,
Ride)`` and 1,413 more like it. Replacing each distinct constant by a *slot* (the same
constant twice, the same slot) gives a formula's *skeleton*; the grounder grounds the
formulas of one skeleton as one program over the product of their slots' domains
(:mod:`mlncla.grounding.skeletons`). Which formulas share a skeleton depends only on the
templates and the predicates' declarations, not on the constants the evidence adds: it
is found here once per model, kept by the model (:attr:`mlncla.model.MLN.skeleton_shapes`)
and pickled with it in the model cache.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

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
from mlncla.model.signature import Signature

__all__ = ["SkeletonShape", "skeleton_shapes"]

# The domain of each slot, the templates (each a single formula: no '+' variables) and
# the constants that fill their slots, in template order; no two members with the same
# constants (a formula written twice is grounded on its own).
SkeletonShape = tuple[tuple[str, ...], tuple[int, ...], tuple[tuple[str, ...], ...]]

# tokens, slot domains, hard, variable domains
_Key = tuple[tuple[object, ...], tuple[str, ...], bool, tuple[tuple[str, str], ...]]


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
        A constant in an equality (its domain is not fixed by a predicate), or an
        undeclared predicate.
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


def skeleton_shapes(
    formulas: Sequence[tuple[Formula, bool, tuple[tuple[str, str], ...]]],
    plus: Sequence[tuple[str, ...]],
    signature: Signature,
) -> tuple[SkeletonShape, ...]:
    """The groups of at least two formulas (template formula, hard, variable domains)
    without ``+`` variables (``plus``: each one's) sharing a skeleton, with slots, in
    order of their first member.

    >>> from mlncla.syntax import parse_mln
    >>> mln = parse_mln("t = {A, B}\\nP(t)\\nQ(t)\\n1 P(A) => Q(x)\\n2 P(B) => Q(x)\\n")
    >>> mln.skeleton_shapes
    ((('t',), (0, 1), (('A',), ('B',))),)
    """
    domains: dict[str, tuple[str, ...]] = {}

    def domains_of(predicate: str) -> tuple[str, ...]:
        found = domains.get(predicate)
        if found is None:
            found = domains[predicate] = signature.predicate(predicate).domains
        return found

    shapes: dict[_Key, list[tuple[int, tuple[str, ...]]]] = {}
    for index, ((formula, hard, variable_domains), names) in enumerate(
        zip(formulas, plus, strict=True)
    ):
        if names:
            continue
        try:
            tokens, slot_domains, constants = _shape(formula, domains_of)
        except (LookupError, TypeError):  # TypeError: a node kind the walk does not know
            continue
        if not slot_domains:
            continue
        key: _Key = (tokens, slot_domains, hard, variable_domains)
        listed = shapes.get(key)
        if listed is None:
            listed = shapes[key] = []
        listed.append((index, constants))
    groups = []
    for (_, slot_domains, _, _), listed in shapes.items():
        members, seen = [], set()
        for index, constants in listed:
            if constants not in seen:
                seen.add(constants)
                members.append((index, constants))
        if len(members) >= 2:
            groups.append(
                (slot_domains, tuple(i for i, _ in members), tuple(c for _, c in members))
            )
    return tuple(groups)
