"""Checking a formula against a signature and inferring its variables' domains.

Every check raises a subclass of :class:`~mlncla.errors.SemanticError` that points at the
offending token: undeclared predicates (with a did-you-mean), wrong arity, constants outside
a declared domain, variables used at two different domains, misplaced ``+`` markers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from mlncla.errors import (
    ArityError,
    DomainError,
    SemanticError,
    SourceSpan,
    TemplateError,
    TypeConflictError,
    UndeclaredPredicateError,
)
from mlncla.logic import analysis
from mlncla.logic.formula import (
    Atom,
    Constant,
    Equals,
    Exists,
    Forall,
    Formula,
    Variable,
)
from mlncla.model.signature import Signature, closest

__all__ = ["FormulaTyping", "check_atom_signature", "check_atoms", "check_formula"]


@dataclass(frozen=True, slots=True)
class FormulaTyping:
    """What :func:`check_formula` learned: each variable's domain, and new constants."""

    variable_domains: tuple[tuple[str, str], ...]
    new_constants: tuple[tuple[str, str], ...]

    def domain_of(self, variable: str) -> str:
        """The domain of ``variable`` (a ``KeyError`` if the formula has no such variable)."""
        return dict(self.variable_domains)[variable]


def undeclared_predicate(name: str, signature: Signature, span: SourceSpan | None) -> SemanticError:
    guess = closest(name, (p.name for p in signature.predicates))
    message = f"predicate '{name}' is not declared"
    if guess is not None:
        message += f"; did you mean '{guess}'?"
    return UndeclaredPredicateError(
        message,
        span=span,
        hint=f"declare it before its first use, e.g. '{name}(type1, type2)'"
        if guess is None
        else None,
    )


def check_atom_signature(
    predicate: str, arity: int, signature: Signature, span: SourceSpan | None
) -> None:
    """Raise if ``predicate`` is undeclared or used with the wrong number of arguments."""
    if not signature.has_predicate(predicate):
        raise undeclared_predicate(predicate, signature, span)
    decl = signature.predicate(predicate)
    if decl.arity != arity:
        shown = f"{decl.name}({', '.join(decl.domains)})"
        raise ArityError(
            f"predicate '{predicate}' takes {decl.arity} argument"
            f"{'s' if decl.arity != 1 else ''} but is given {arity}",
            span=span,
            hint=f"it is declared as {shown}",
        )


def constant_outside_domain(
    constant: str, domain: str, signature: Signature, span: SourceSpan | None, where: str
) -> DomainError:
    decl = signature.domain(domain)
    guess = closest(constant, decl.constants)
    message = f"constant '{constant}' ({where}) is not in the declared domain '{domain}'"
    if guess is not None:
        message += f"; did you mean '{guess}'?"
    return DomainError(
        message,
        span=span,
        hint=f"add it to the declaration of '{domain}' ({len(decl)} constants) or fix the spelling",
    )


def check_formula(formula: Formula, signature: Signature) -> FormulaTyping:
    """Validate ``formula`` against ``signature`` and infer the domain of every variable.

    Raises
    ------
    UndeclaredPredicateError, ArityError, DomainError, TypeConflictError, TemplateError

    Examples
    --------
    >>> from mlncla.logic import Atom
    >>> from mlncla.model.signature import PredicateDecl
    >>> sig = Signature().with_predicate(PredicateDecl("Friends", ("person", "person")))
    >>> f = Atom("Friends", (Variable("x"), Constant("Anna")))
    >>> check_formula(f, sig)
    FormulaTyping(variable_domains=(('x', 'person'),), new_constants=(('person', 'Anna'),))
    """
    _check_scopes(formula)
    typing = _AtomTyping(signature)
    for atom in analysis.atoms(formula):
        typing.atom(atom)
    bind, constant_in, domains = typing.bind, typing.constant_in, typing.domains
    equalities: list[Equals] = []

    def collect(node: Formula) -> None:
        if isinstance(node, Equals):
            equalities.append(node)
        for child in analysis.children(node):
            collect(child)

    collect(formula)
    # Propagate domains across '=' until nothing changes: x = y shares one domain.
    changed = True
    while changed:
        changed = False
        for eq in equalities:
            for a, b in ((eq.left, eq.right), (eq.right, eq.left)):
                if not (isinstance(a, Variable) and a.name in domains):
                    continue
                where = f"'=' with '{a.name}'"
                if isinstance(b, Variable):
                    changed = changed or b.name not in domains
                    bind(b, domains[a.name], where)
                else:
                    constant_in(b, domains[a.name], where)

    for term in analysis.terms(formula):
        if isinstance(term, Variable) and term.name not in domains:
            error = TemplateError if term.plus else TypeConflictError
            raise error(
                f"cannot tell the domain of variable '{term.name}': it occurs only in equalities",
                span=term.span,
                hint="use it as an argument of a predicate too",
            )
    return typing.result()


def check_atoms(atoms: Sequence[Atom], signature: Signature) -> FormulaTyping:
    """:func:`check_formula` for a formula without quantifiers or equalities, given its
    atoms left to right (every variable is then an argument of one of them).

    Raises
    ------
    UndeclaredPredicateError, ArityError, DomainError, TypeConflictError

    Examples
    --------
    >>> from mlncla.model.signature import PredicateDecl
    >>> sig = Signature().with_predicate(PredicateDecl("Friends", ("person", "person")))
    >>> check_atoms([Atom("Friends", (Variable("x"), Constant("Anna")))], sig)
    FormulaTyping(variable_domains=(('x', 'person'),), new_constants=(('person', 'Anna'),))
    """
    typing = _AtomTyping(signature)
    for atom in atoms:
        typing.atom(atom)
    return typing.result()


class _AtomTyping:
    """Domains of variables and new constants, gathered atom by atom."""

    __slots__ = ("domains", "first_use", "new_constants", "signature")

    def __init__(self, signature: Signature) -> None:
        self.signature = signature
        self.domains: dict[str, str] = {}
        self.first_use: dict[str, str] = {}
        self.new_constants: dict[tuple[str, str], None] = {}

    def atom(self, atom: Atom) -> None:
        check_atom_signature(atom.predicate, len(atom.args), self.signature, atom.span)
        decl = self.signature.predicate(atom.predicate)
        for position, (term, domain) in enumerate(zip(atom.args, decl.domains, strict=True)):
            if isinstance(term, Variable):
                if self.domains.get(term.name) != domain:
                    self.bind(term, domain, f"argument {position + 1} of {atom.predicate}")
            else:
                self.constant_in(term, domain, f"argument {position + 1} of {atom.predicate}")

    def bind(self, variable: Variable, domain: str, where: str) -> None:
        known = self.domains.get(variable.name)
        if known is None:
            self.domains[variable.name] = domain
            self.first_use[variable.name] = where
        elif known != domain:
            raise TypeConflictError(
                f"variable '{variable.name}' is used as '{domain}' ({where}) "
                f"and as '{known}' ({self.first_use[variable.name]})",
                span=variable.span,
                hint="use two different variables, or fix the predicate declarations",
            )

    def constant_in(self, constant: Constant, domain: str, where: str) -> None:
        signature = self.signature
        decl = signature.domain(domain)
        if constant.name in signature.constant_index(domain):
            return
        if decl.declared:
            raise constant_outside_domain(constant.name, domain, signature, constant.span, where)
        self.new_constants.setdefault((domain, constant.name))

    def result(self) -> FormulaTyping:
        return FormulaTyping(tuple(self.domains.items()), tuple(self.new_constants))


def _check_scopes(formula: Formula) -> None:
    """Quantified variables must not shadow others, and may not carry a '+'."""
    free = set(analysis.free_variables(formula))

    def term_spans(node: Formula, name: str) -> SourceSpan | None:
        for term in analysis.terms(node):
            if isinstance(term, Variable) and term.name == name:
                return term.span
        return None

    def visit(node: Formula, bound: frozenset[str]) -> None:
        if isinstance(node, Exists | Forall):
            for name in node.variables:
                if name in bound or name in free:
                    raise SemanticError(
                        f"quantified variable '{name}' shadows another variable of the same name",
                        span=term_spans(node.body, name),
                        hint="rename one of them",
                    )
            plus = [
                t
                for t in analysis.terms(node.body)
                if isinstance(t, Variable) and t.plus and t.name in node.variables
            ]
            if plus:
                raise TemplateError(
                    f"'+' on quantified variable '{plus[0].name}'",
                    span=plus[0].span,
                    hint="'+' expands free variables only; remove the '+' or the quantifier",
                )
            bound = bound | frozenset(node.variables)
        for child in analysis.children(node):
            visit(child, bound)

    visit(formula, frozenset())
