"""The canonical printer: ``parse(print(x)) == x`` for formulas, MLNs and databases.

Parentheses are written only where Alchemy's precedence (``!`` > ``^`` > ``v`` > ``=>`` >
``<=>``, binary connectives left-associative) needs them; a quantifier is parenthesised
unless it is the whole formula (its scope extends as far right as possible).
"""

from __future__ import annotations

import re

import numpy as np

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
from mlncla.model.evidence import Database, GroundLiteral, Truth
from mlncla.model.mln import MLN
from mlncla.model.signature import Domain, PredicateDecl

__all__ = [
    "format_database",
    "format_declaration",
    "format_domain",
    "format_formula",
    "format_literal",
    "format_mln",
    "format_term",
    "format_weight",
]

# Alchemy's identifiers: primes after the first character, hyphens inside ("Obj-1", "k'").
_IDENTIFIER_TAIL = r"[A-Za-z0-9_']*(-[A-Za-z0-9_']+)*"
_BARE_CONSTANT = re.compile(rf"[A-Z_]{_IDENTIFIER_TAIL}|0|-?[1-9][0-9]*")  # "-0" reads as "0"
_VARIABLE = re.compile(rf"[a-z]{_IDENTIFIER_TAIL}")
_KEYWORDS = {"exist", "forall"}  # case-blind, as the lexer reads them

# Binding strength of each connective; larger binds tighter.
_IFF, _IMPLIES, _OR, _AND, _NOT = 1, 2, 3, 4, 5


def format_term(term: Term) -> str:
    """Alchemy text of a term: a variable, or a constant (quoted when it is not a name).

    Raises
    ------
    ValueError
        A variable name the parser would not read as that variable, or a constant with a
        double quote or a line break.

    >>> format_term(Variable("v")), format_term(Constant("Obj-1")), format_term(Constant("Exist"))
    ('v', 'Obj-1', '"Exist"')
    """
    if isinstance(term, Variable):
        if not _VARIABLE.fullmatch(term.name) or term.name.lower() in _KEYWORDS:
            raise ValueError(f"{term.name!r} cannot be written as a variable in Alchemy syntax")
        return ("+" if term.plus else "") + term.name
    name = term.name
    if _BARE_CONSTANT.fullmatch(name) and name.lower() not in _KEYWORDS:
        return name
    if '"' in name or "\n" in name:
        raise ValueError(f"constant {name!r} cannot be written in Alchemy syntax")
    return f'"{name}"'


def _equality(left: Term, right: Term, symbol: str) -> str:
    for term in (left, right):
        if isinstance(term, Variable) and term.plus:
            raise ValueError(f"'+{term.name}' in an equality cannot be written in Alchemy syntax")
    return f"{format_term(left)} {symbol} {format_term(right)}"


def _atom(atom: Atom) -> str:
    return f"{atom.predicate}({', '.join(format_term(t) for t in atom.args)})"


def _wrap(text: str, needed: bool) -> str:
    return f"({text})" if needed else text


def format_formula(formula: Formula) -> str:
    """Alchemy text of a formula.

    >>> from mlncla.logic.formula import Atom, Implies, Not, Variable
    >>> x = Variable("x")
    >>> format_formula(Implies(Atom("Smokes", (x,)), Not(Atom("Healthy", (x,)))))
    'Smokes(x) => !Healthy(x)'
    """
    return _format(formula, 0, top=True)


def _format(node: Formula, context: int, *, top: bool = False) -> str:
    match node:
        case Atom():
            return _atom(node)
        case Equals(left, right):
            return _equality(left, right, "=")
        case Not(Equals(left, right)):
            return _equality(left, right, "!=")
        case Not(operand):
            return "!" + _format(operand, _NOT)
        case And(operands) | Or(operands):
            if len(operands) < 2:
                raise ValueError(
                    f"cannot print a {type(node).__name__} of {len(operands)} operand(s)"
                )
            level, symbol, kind = (_AND, " ^ ", And) if isinstance(node, And) else (_OR, " v ", Or)
            # Nested same-kind operands keep their parentheses so the tree round-trips.
            parts = [
                _wrap(_format(op, level), isinstance(op, kind))
                if i == 0
                else _format(op, level + 1)
                for i, op in enumerate(operands)
            ]
            return _wrap(symbol.join(parts), context > level)
        case Implies(left, right):
            text = f"{_format(left, _IMPLIES)} => {_format(right, _IMPLIES + 1)}"
            return _wrap(text, context > _IMPLIES)
        case Iff(left, right):
            text = f"{_format(left, _IFF)} <=> {_format(right, _IFF + 1)}"
            return _wrap(text, context > _IFF)
        case Exists(names, body) | Forall(names, body):
            keyword = "EXIST" if isinstance(node, Exists) else "FORALL"
            if not names:
                raise ValueError(f"{keyword} without variables cannot be printed")
            text = f"{keyword} {','.join(names)} {_format(body, 0, top=True)}"
            return _wrap(text, not top)
    raise TypeError(f"not a formula: {node!r}")


def format_weight(weight: float) -> str:
    """Shortest text that reads back as exactly the same float64."""
    if not np.isfinite(weight):
        raise ValueError(f"weight {weight} is not finite")
    return repr(float(weight))


def format_domain(domain: Domain) -> str:
    """``person = {Anna, Bob}``: a domain as Alchemy text, constants quoted where needed."""
    return f"{domain.name} = {{{', '.join(format_term(Constant(c)) for c in domain.constants)}}}"


def format_declaration(decl: PredicateDecl) -> str:
    """``Outcome(throw, face!)``, or ``location locOf(robot)`` for a function."""
    if decl.function:
        return f"{decl.domains[0]} {decl.name}({', '.join(decl.domains[1:])})"
    args = [f"{d}!" if i == decl.block else d for i, d in enumerate(decl.domains)]
    return f"{decl.name}({', '.join(args)})"


def format_mln(mln: MLN, *, expand: bool = False) -> str:
    """Alchemy text of an MLN: declared domains, predicates, then formulas.

    A ``+`` template is written as the template while all its formulas still have the
    template's weight; once weights differ (after learning), or with ``expand=True``, each
    formula is written on its own line with its weight — the form Alchemy writes and reads.
    Open domains are not written: their constants come back from formulas and evidence.
    """
    lines = [format_domain(d) for d in mln.signature.domains if d.declared]
    lines += [format_declaration(p) for p in mln.signature.predicates]
    by_template: list[list[int]] = [[] for _ in mln.templates]
    for i, f in enumerate(mln.formulas):
        by_template[f.template].append(i)
    for t_index, template in enumerate(mln.templates):
        members = by_template[t_index]
        weights = mln.weights[members]
        same = bool(np.all(weights == template.initial_weight))
        if template.hard:
            if template.plus_variables and expand:
                lines += [format_formula(mln.formulas[i].formula) + "." for i in members]
            else:
                lines.append(format_formula(template.formula) + ".")
        elif template.plus_variables and (expand or not same):
            lines += [
                f"{format_weight(mln.weights[i])} {format_formula(mln.formulas[i].formula)}"
                for i in members
            ]
        elif not template.plus_variables and members:
            weight = float(mln.weights[members[0]])
            text = format_formula(template.formula)
            unweighted = template.weight is None and weight == 0.0 and not expand
            lines.append(text if unweighted else f"{format_weight(weight)} {text}")
        else:
            text = format_formula(template.formula)
            lines.append(
                text if template.weight is None else f"{format_weight(template.weight)} {text}"
            )
    return "\n".join(lines) + "\n"


def format_literal(literal: GroundLiteral) -> str:
    """``P(A, B)``, ``!P(A, B)``, ``?P(A, B)``; a function value ``Kitchen = locOf(R2)``."""
    mark = {Truth.TRUE: "", Truth.FALSE: "!", Truth.UNKNOWN: "?"}[literal.truth]
    if literal.function:
        value, *rest = (format_term(Constant(a)) for a in literal.args)
        return f"{mark}{value} = {literal.predicate}({', '.join(rest)})"
    args = ", ".join(format_term(Constant(a)) for a in literal.args)
    return f"{mark}{literal.predicate}({args})"


def format_database(database: Database) -> str:
    """One literal per line."""
    return "".join(format_literal(lit) + "\n" for lit in database.literals)
