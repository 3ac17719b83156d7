"""Clause refinement operators of Kok & Domingos (2005), over a signature.

From a clause c the search moves to

* ``c v L`` -- add a literal L of either sign whose arguments are, per position, a variable
  of c of the argument's domain, a new variable, or (for domains whose constants may
  appear) a slot; L must share at least one variable with c, so clauses stay connected.
  A unit clause is extended with either sign of its literal, as Alchemy does;
* ``c - L`` -- remove a literal (clauses of three or more literals; the rest must stay
  connected);
* ``c`` with one literal's sign flipped (clauses of two or more literals).

Refinements respect the caps on variables and literals and are returned canonical and
proper (no repeated literal, no tautology), without duplicates.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable
from dataclasses import dataclass

from mlncla.model.signature import Signature
from mlncla.structure.clauses import Clause, ClauseLiteral, ClauseTerm, Slot, Var

__all__ = ["Language", "refinements", "unit_clauses"]


@dataclass(frozen=True, kw_only=True)
class Language:
    """The clauses a search may build: their predicates, caps, and constants allowed.

    ``constant_domains`` are the (declared, finite) domains whose constants may fill an
    argument, through a slot.
    """

    signature: Signature
    predicates: tuple[str, ...]
    max_variables: int
    max_literals: int
    constant_domains: frozenset[str] = frozenset()

    def allows(self, clause: Clause) -> bool:
        """Within the caps, built from the language's predicates, proper and connected."""
        allowed = set(self.predicates)
        return (
            len(clause) <= self.max_literals
            and len(clause.variables()) <= self.max_variables
            and all(lit.predicate in allowed for lit in clause.literals)
            and clause.is_proper()
            and clause.is_connected()
        )


def unit_clauses(language: Language) -> list[Clause]:
    """Per predicate: ``P(x1, ..., xn)`` and, where constants are allowed, every version
    with some arguments slots (at least one argument stays a variable)."""
    units = []
    for name in language.predicates:
        decl = language.signature.predicate(name)
        options = [
            (False, True) if domain in language.constant_domains else (False,)
            for domain in decl.domains
        ]
        for pattern in itertools.product(*options):
            if decl.arity and all(pattern):
                continue
            args: list[ClauseTerm] = []
            for position, slot in enumerate(pattern):
                args.append(Slot(position) if slot else Var(position))
            units.append(Clause((ClauseLiteral(True, name, tuple(args)),)).canonical())
    return list(dict.fromkeys(units))


def refinements(clause: Clause, language: Language) -> list[Clause]:
    """Every clause one operator away from ``clause`` (canonical, proper, deduplicated)."""
    found: dict[Clause, None] = {}
    starts = [clause]
    if len(clause) == 1:
        starts.append(Clause((clause.literals[0].negated(),)))
    for start in starts:
        for new in _add_literal(start, language):
            found.setdefault(new)
    if len(clause) >= 3:
        for i in range(len(clause)):
            rest = Clause(clause.literals[:i] + clause.literals[i + 1 :])
            if rest.is_connected():
                found.setdefault(rest.canonical())
    if len(clause) >= 2:
        for i, lit in enumerate(clause.literals):
            flipped = Clause((*clause.literals[:i], lit.negated(), *clause.literals[i + 1 :]))
            found.setdefault(flipped.canonical())
    found.pop(clause.canonical(), None)
    return [c for c in found if language.allows(c)]


def _add_literal(clause: Clause, language: Language) -> Iterable[Clause]:
    if len(clause) >= language.max_literals:
        return
    signature = language.signature
    domains = clause.term_domains(signature)
    variables = clause.variables()
    next_var = max(variables, default=-1) + 1
    next_slot = max(clause.slots(), default=-1) + 1
    for name in language.predicates:
        decl = signature.predicate(name)
        choices = []
        for domain in decl.domains:
            options: list[ClauseTerm | None] = [
                Var(v) for v in variables if domains[Var(v)] == domain
            ]
            options.append(None)  # a new variable
            if domain in language.constant_domains:
                options.append(Slot(-1))  # a new slot
            choices.append(options)
        for combo in itertools.product(*choices):
            if variables and not any(isinstance(t, Var) for t in combo):
                continue
            new_vars = sum(1 for t in combo if t is None)
            if len(variables) + new_vars > language.max_variables:
                continue
            args: list[ClauseTerm] = []
            fresh_var, fresh_slot = next_var, next_slot
            for term in combo:
                if term is None:
                    args.append(Var(fresh_var))
                    fresh_var += 1
                elif isinstance(term, Slot):
                    args.append(Slot(fresh_slot))
                    fresh_slot += 1
                else:
                    args.append(term)
            for positive in (True, False):
                literal = ClauseLiteral(positive, name, tuple(args))
                grown = Clause((*clause.literals, literal))
                if grown.is_proper():
                    yield grown.canonical()
