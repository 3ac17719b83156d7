"""Functional (exactly-one) properties: which predicates get a ``!`` block, and the check
that a step's evidence keeps them.

``HasWeight(object, weight!)`` says every object has exactly one weight (Alchemy's
block). A knowledge base is told so at creation (``kb init --functional``): by name, or
``auto``, which marks a predicate's argument functional when every constant of the other
arguments' domains seen in the initial evidence has exactly one true value for it.

A step's evidence is a training world, closed world as in Alchemy's ``learnwts``: every
block of the step's constants must hold exactly one true atom. :func:`check_step_blocks`
says which atoms break that before anything is trained or stored.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence

from mlncla.errors import BlockConstraintError, SemanticError
from mlncla.model.evidence import Database, GroundLiteral, Truth
from mlncla.model.mln import MLN
from mlncla.model.signature import PredicateDecl, Signature
from mlncla.model.typing import undeclared_predicate
from mlncla.syntax.printer import format_declaration

__all__ = [
    "block_changes",
    "check_step_blocks",
    "declare_functional",
    "functional_arguments",
]

# At most this many atoms are named in an error message; the rest are counted.
SHOWN = 5


def _seen_constants(databases: Iterable[Database], signature: Signature) -> dict[str, set[str]]:
    seen: dict[str, set[str]] = {}
    for db in databases:
        for lit in db.literals:
            if not signature.has_predicate(lit.predicate):
                continue
            for constant, domain in zip(
                lit.args, signature.predicate(lit.predicate).domains, strict=True
            ):
                seen.setdefault(domain, set()).add(constant)
    return seen


def _rest(args: tuple[str, ...], position: int) -> tuple[str, ...]:
    return args[:position] + args[position + 1 :]


def functional_arguments(signature: Signature, databases: Sequence[Database]) -> dict[str, int]:
    """Predicate -> argument that is functional in ``databases`` (``auto``'s rule).

    A property ``P(object, value)`` (two or more arguments, the value last) is functional
    when every combination of constants of the other arguments' domains that the
    evidence mentions (in any predicate) has exactly one true atom of it, and none is
    unknown. Only the last argument is tried: a first argument that happens to be unique
    in a small sample (each category listing one object) is not a property.

    >>> from mlncla.syntax import parse_database, parse_mln
    >>> mln = parse_mln("HasWeight(object, weight)\\nIsA(object, category)")
    >>> db = parse_database("HasWeight(Cup, W1)\\nIsA(Cup, Vessel)\\nIsA(Cup, Container)\\n"
    ...                     "HasWeight(Axe, W2)\\nIsA(Axe, Tool)")
    >>> functional_arguments(mln.signature, [db])
    {'HasWeight': 1}
    """
    seen = _seen_constants(databases, signature)
    literals: dict[str, list[GroundLiteral]] = {}
    for db in databases:
        for lit in db.literals:
            literals.setdefault(lit.predicate, []).append(lit)
    found: dict[str, int] = {}
    for decl in signature.predicates:
        given = literals.get(decl.name, [])
        if decl.arity < 2 or not given or any(lit.truth == Truth.UNKNOWN for lit in given):
            continue
        true_args = {lit.args for lit in given if lit.truth == Truth.TRUE}
        position = decl.arity - 1
        subjects = math.prod(len(seen.get(d, ())) for d in decl.domains[:position])
        values = Counter(args[:position] for args in true_args)
        if subjects and len(values) == subjects and set(values.values()) == {1}:
            found[decl.name] = position
    return found


def declare_functional(
    mln: MLN, functional: str | Sequence[str], databases: Sequence[Database] = ()
) -> MLN:
    """``mln`` with functional predicates marked ``!``.

    Parameters
    ----------
    functional
        ``"none"`` (the declarations as written), ``"auto"`` (see
        :func:`functional_arguments`, over ``databases``) or predicate names (their last
        argument becomes the block, unless they already have one).

    Raises
    ------
    SemanticError
        ``auto`` without evidence, or a predicate of fewer than two arguments.
    UndeclaredPredicateError
        A name that is not declared (with the closest declared one).

    >>> from mlncla.syntax import parse_mln
    >>> mln = declare_functional(parse_mln("HasSize(object, size)"), ["HasSize"])
    >>> mln.signature.predicate("HasSize").block
    1
    """
    signature = mln.signature
    if isinstance(functional, str) and functional in ("none", "auto"):
        if functional == "none":
            return mln
        if not databases:
            raise SemanticError(
                "--functional auto finds functional properties in the initial evidence, "
                "but none is given",
                hint="pass the initial evidence (kb init --db TRAIN.db), or name the "
                "predicates: --functional HasWeight,HasSize",
            )
        blocks = functional_arguments(signature, databases)
    else:
        names = [functional] if isinstance(functional, str) else list(functional)
        blocks = {}
        for name in names:
            if not signature.has_predicate(name):
                raise undeclared_predicate(name, signature, None)
            decl = signature.predicate(name)
            if decl.arity < 2:
                raise SemanticError(
                    f"predicate '{format_declaration(decl)}' has one argument: a functional "
                    "property needs a subject and a value",
                    hint="name predicates such as HasWeight(object, weight)",
                )
            blocks[name] = decl.arity - 1 if decl.block is None else decl.block
    return mln.with_signature(with_blocks(signature, blocks))


def with_blocks(signature: Signature, blocks: Mapping[str, int]) -> Signature:
    """``signature`` with the given predicates' ``!`` argument set."""
    predicates = tuple(
        PredicateDecl(p.name, p.domains, blocks[p.name], p.span, p.function)
        if p.name in blocks and not p.function
        else p
        for p in signature.predicates
    )
    return Signature(signature.domains, predicates)


def block_changes(before: Signature, after: Signature) -> tuple[str, ...]:
    """``"HasWeight(object, weight) -> HasWeight(object, weight!)"`` per predicate whose
    ``!`` changed."""
    return tuple(
        f"{format_declaration(before.predicate(p.name))} -> {format_declaration(p)}"
        for p in after.predicates
        if before.has_predicate(p.name) and before.predicate(p.name).block != p.block
    )


def check_step_blocks(signature: Signature, databases: Sequence[Database]) -> None:
    """Every block of the step's constants has exactly one true atom.

    The step's evidence is closed world (a training world): a block whose subject the
    step mentions but which lists no true value for it is violated, as is a block with
    two true values.

    Raises
    ------
    BlockConstraintError
        Naming the atoms (and where the first is written).
    """
    blocked = [p for p in signature.predicates if p.block is not None]
    if not blocked or not databases:
        return
    seen = _seen_constants(databases, signature)
    for decl in blocked:
        assert decl.block is not None
        true: dict[tuple[str, ...], list[GroundLiteral]] = {}
        for db in databases:
            for lit in db.literals:
                if lit.predicate == decl.name and lit.truth == Truth.TRUE:
                    true.setdefault(_rest(lit.args, decl.block), []).append(lit)
        doubled = {k: v for k, v in true.items() if len({lit.args for lit in v}) > 1}
        if doubled:
            rest, lits = next(iter(doubled.items()))
            atoms = sorted(dict.fromkeys(_shown(lit) for lit in lits))
            where = f" ({lits[0].span})" if lits[0].span is not None else ""
            raise BlockConstraintError(
                f"{' and '.join(atoms)} are {'both' if len(atoms) == 2 else 'all'} true{where}, "
                f"but {format_declaration(decl)} is functional: exactly one value per "
                f"{', '.join(rest) or 'world'}" + _more(len(doubled) - 1, "other block"),
                span=lits[-1].span,
                hint="keep one value, or redeclare the predicate without '!' in the step's "
                f".mln ({decl.name}({', '.join(decl.domains)}))",
            )
        others = [sorted(seen.get(d, ())) for d in _rest(decl.domains, decl.block)]
        missing = [rest for rest in _product(others) if rest not in true]
        if missing:
            shown = ", ".join(", ".join(rest) for rest in missing[:SHOWN])
            raise BlockConstraintError(
                f"{len(missing)} block(s) of functional {format_declaration(decl)} have no true "
                f"value in the step's evidence, which is closed world: {shown}"
                + _more(len(missing) - SHOWN, "more"),
                span=decl.span,
                hint=f"give each its {decl.domains[decl.block]} (e.g. "
                f"{_example(decl, missing[0])}), or redeclare the predicate without '!' in "
                f"the step's .mln ({decl.name}({', '.join(decl.domains)}))",
            )


def _product(pools: list[list[str]]) -> list[tuple[str, ...]]:
    combos: list[tuple[str, ...]] = [()]
    for pool in pools:
        combos = [(*c, x) for c in combos for x in pool]
    return combos


def _shown(lit: GroundLiteral) -> str:
    return f"{lit.predicate}({','.join(lit.args)})"


def _example(decl: PredicateDecl, rest: tuple[str, ...]) -> str:
    assert decl.block is not None
    args = list(rest)
    args.insert(decl.block, decl.domains[decl.block].upper())
    return f"{decl.name}({','.join(args)})"


def _more(count: int, what: str) -> str:
    return f" (and {count} {what})" if count > 0 else ""
