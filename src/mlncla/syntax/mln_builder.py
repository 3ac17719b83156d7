"""Statements of a ``.mln`` file into a signature and formula templates (Alchemy's rules).

Statements are processed in file order (``#include`` splices a file in place):

* ``t = {A, B}`` and ``n = {1,...,5}`` declare finite domains;
* a bare atom whose predicate is not yet declared (``Smokes(person)``,
  ``Outcome(throw, face!)``) declares the predicate; once declared, the same line is a
  unit formula;
* ``location locOf(robot)`` declares a function (see :mod:`mlncla.syntax.functions`);
* anything else is a formula: ``[weight] formula`` (soft; no weight means 0, to be learned)
  or ``formula.`` (hard). Formula constants join their argument's domain if it is open.
  ``*`` atoms expand into one formula per sign combination; a quantified variable that
  shadows another is renamed apart.

The statements come from either reader (:mod:`mlncla.syntax.mln_statements`); this module
does not load lark.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mlncla.errors import (
    ArityError,
    DeclarationError,
    MlnSyntaxError,
    SourceSpan,
    TypeConflictError,
    UndeclaredPredicateError,
    UnsupportedSyntaxError,
)
from mlncla.logic.formula import Atom, Formula, Variable
from mlncla.model.mln import FormulaTemplate
from mlncla.model.signature import Domain, PredicateDecl, Signature
from mlncla.model.typing import FormulaTyping, check_atoms, check_formula
from mlncla.syntax.functions import FunctionUse
from mlncla.syntax.includes import include_target, read_included
from mlncla.syntax.mln_statements import (
    DeclarationAtom,
    DomainStatement,
    FormulaStatement,
    FunctionStatement,
    IncludeStatement,
    PlainFormulaStatement,
    TypeStatement,
)
from mlncla.syntax.scoping import rename_shadowed
from mlncla.syntax.signs import STAR, expand_signs
from mlncla.syntax.source import SourceText
from mlncla.syntax.type_items import type_constants

__all__ = ["ModelBuilder"]

_TYPE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_']*(-[A-Za-z0-9_']+)*")


@dataclass
class ModelBuilder:
    """Statements, in file order, into a signature and formula templates.

    ``read`` gives the statements of a text: of the file itself and of each file it
    includes (the grammar's reader; the plain-line reader never yields an include).
    """

    read: Callable[[SourceText], list[object]]
    signature: Signature = field(default_factory=Signature)
    templates: list[FormulaTemplate] = field(default_factory=list)
    including: list[Path] = field(default_factory=list)
    # Predicates of the signature given to the parser (a knowledge base's): the text may
    # declare one again with another '!' (a step making a property functional, or not).
    inherited: set[str] = field(default_factory=set)

    def __post_init__(self) -> None:
        self.inherited = {p.name for p in self.signature.predicates}

    def run(self, source: SourceText, directory: Path | None) -> None:
        """Add the statements of ``source`` and of the files it includes, in file order.

        Parameters
        ----------
        source : SourceText
            The text to read.
        directory : Path or None
            Where relative ``#include`` paths of ``source`` are resolved (None: the working
            directory).

        Raises
        ------
        MlnSyntaxError
            If a statement is malformed or a formula is nested too deeply to check.
        DeclarationError, UndeclaredPredicateError, ArityError, TypeConflictError
            If a declaration or formula contradicts the signature or the declarations.
        UnsupportedSyntaxError
            If a statement uses syntax of another system (a Tuffy ``*`` declaration).
        IncludeError
            If an included file cannot be found or read, is part of a cycle, or the chain of
            includes is too deep.
        """
        # An explicit stack of open files, not recursion: include chains of any depth up
        # to MAX_INCLUDE_DEPTH read without touching Python's recursion limit.
        stack: list[tuple[Iterator[object], Path | None, bool]] = [
            (iter(self.read(source)), directory, False)
        ]
        while stack:
            statements, here, included = stack[-1]
            statement = next(statements, None)
            if statement is None:
                stack.pop()
                if included:
                    self.including.pop()
                continue
            match statement:
                case TypeStatement():
                    self.type_declaration(statement)
                case DomainStatement():
                    self.declare_domain(statement.name, statement.constants, statement.span)
                case PlainFormulaStatement():
                    self.formula(statement.statement, statement.atoms)
                case IncludeStatement():
                    target, resolved = include_target(statement, here, self.including)
                    text = read_included(statement, target)
                    self.including.append(resolved)
                    stack.append((iter(self.read(text)), resolved.parent, True))
                case FunctionStatement():
                    self.function_declaration(statement)
                case FormulaStatement():
                    try:
                        self.formula(statement)
                    except RecursionError:
                        raise MlnSyntaxError(
                            "this formula is nested too deeply to check",
                            span=statement.span,
                            hint="split the formula into several",
                        ) from None

    # -- declarations --------------------------------------------------------------------
    def type_declaration(self, statement: TypeStatement) -> None:
        """Declare the domain of a ``name = {...}`` statement (ranges expanded)."""
        self.declare_domain(statement.name, type_constants(statement), statement.span)

    def declare_domain(self, name: str, constants: tuple[str, ...], span: SourceSpan) -> None:
        """Declare domain ``name`` with ``constants``; declaring a known domain again adds
        the new constants after its own."""
        sig = self.signature
        if sig.has_domain(name):
            old = sig.domain(name)
            merged = tuple(dict.fromkeys((*old.constants, *constants)))
            domain = Domain(name, merged, True, old.span or span)
        else:
            domain = Domain(name, constants, True, span)
        self.signature = sig.with_domain(domain)

    def predicate_declaration(
        self, statement: FormulaStatement, atom: Atom | DeclarationAtom
    ) -> None:
        """Declare the predicate of ``atom``, whose arguments name its types (``!``: its block).

        Raises
        ------
        DeclarationError
            If the statement has a weight or a final ``.``, an argument is not a type name, or
            it carries a ``+``.
        """
        if statement.weight is not None or statement.hard:
            raise DeclarationError(
                f"predicate declaration {atom.predicate}(...) cannot have a weight or a '.'",
                span=statement.weight_span or statement.span,
                hint="declare the predicate on its own line, then write the formula",
            )
        types = []
        for term in atom.args:
            if not _TYPE_NAME.fullmatch(term.name):
                raise DeclarationError(
                    f"'{term.name}' is not a type name (declaring {atom.predicate})",
                    span=term.span,
                    hint="type names are identifiers such as 'person'",
                )
            if isinstance(term, Variable) and term.plus:
                raise DeclarationError(
                    f"'+' in the declaration of {atom.predicate}",
                    span=term.span,
                    hint="'+' belongs in formulas; declarations list types",
                )
            types.append(term.name)
        block = atom.block if isinstance(atom, DeclarationAtom) else None
        self.declare(PredicateDecl(atom.predicate, tuple(types), block, atom.span))

    def function_declaration(self, statement: FunctionStatement) -> None:
        """``location locOf(robot)``: the predicate ``locOf(location, robot)`` whose result
        (first) argument is an exactly-one block."""
        spans = (statement.span, *statement.type_spans)
        for name, span in zip((statement.result, *statement.arguments), spans, strict=True):
            if not _TYPE_NAME.fullmatch(name):
                raise DeclarationError(
                    f"'{name}' is not a type name (declaring function {statement.name})",
                    span=span,
                    hint="write 'returntype name(argtype, ...)'",
                )
        domains = (statement.result, *statement.arguments)
        decl = PredicateDecl(statement.name, domains, 0, statement.span, function=True)
        self.declare(decl)

    def declare(self, decl: PredicateDecl) -> None:
        """Add ``decl`` to the signature; the same declaration again is accepted, and a
        predicate of the given signature may be declared again with another ``!``.

        Raises
        ------
        DeclarationError
            If the predicate is already declared differently.
        """
        if self.signature.has_predicate(decl.name):
            old = self.signature.predicate(decl.name)
            redeclared = decl.name in self.inherited
            self.inherited.discard(decl.name)
            if redeclared and (old.domains, old.function) == (decl.domains, decl.function):
                self.signature = self.signature.with_predicate(decl)
                return
            if (old.domains, old.block, old.function) != (decl.domains, decl.block, decl.function):
                where = f" at {old.span}" if old.span is not None else ""
                raise DeclarationError(
                    f"{'function' if old.function else 'predicate'} '{decl.name}' is declared "
                    f"again differently (first as {_shown(old)}{where})",
                    span=decl.span,
                    hint="keep one declaration",
                )
            return
        self.signature = self.signature.with_predicate(decl)

    def _undoes_block(self, body: Atom) -> bool:
        """``Shape(object, shape)`` in a step's text, for a ``Shape(object, shape!)`` of
        the given signature: the declaration again without its '!', not a unit formula
        (its variables are spelled as the argument types, as a declaration is)."""
        if body.predicate not in self.inherited:
            return False
        old = self.signature.predicate(body.predicate)
        return (
            old.block is not None
            and not old.function
            and len(body.args) == old.arity
            and all(
                isinstance(term, Variable) and not term.plus and term.name == domain
                for term, domain in zip(body.args, old.domains, strict=True)
            )
        )

    # -- formulas ------------------------------------------------------------------------
    def formula(self, statement: FormulaStatement, atoms: tuple[Atom, ...] | None = None) -> None:
        """A formula or a predicate declaration; ``atoms``: those of a plain formula
        (:class:`PlainFormulaStatement`), which needs no renaming or sign expansion."""
        body = statement.body
        if isinstance(body, DeclarationAtom | Atom) and body.predicate.startswith(STAR):
            name = body.predicate[len(STAR) :]
            if not self.signature.has_predicate(name) or isinstance(body, DeclarationAtom):
                raise UnsupportedSyntaxError(
                    f"'*{name}(...)' declares a closed-world predicate in Tuffy/rockIt syntax, "
                    "which is not supported",
                    span=body.span,
                    hint=f"declare it without the '*': '{name}(...)'; a predicate given in the "
                    "evidence is closed world unless it is a query or declared open",
                )
        if isinstance(body, DeclarationAtom):
            self.predicate_declaration(statement, body)
            return
        if (
            isinstance(body, Atom)
            and not body.predicate.startswith(STAR)
            and statement.weight is None
            and not statement.hard
            and (not self.signature.has_predicate(body.predicate) or self._undoes_block(body))
        ):
            self.predicate_declaration(statement, body)
            return
        if statement.hard and statement.weight is not None:
            raise MlnSyntaxError(
                "a hard formula (ending in '.') must not have a weight",
                span=statement.weight_span,
                hint="remove the weight, or the final '.' to make the formula soft",
            )
        if atoms is not None:
            assert not isinstance(body, DeclarationAtom)
            self.add_template(statement, body, check_atoms(atoms, self.signature))
            return
        for use in statement.functions:
            self.check_function(use)
        for formula in expand_signs(rename_shadowed(body)):
            try:
                typing = check_formula(formula, self.signature)
            except TypeConflictError as error:
                raise _about_functions(error, statement.functions, self.signature) from None
            self.add_template(statement, formula, typing)

    def add_template(
        self, statement: FormulaStatement, formula: Formula, typing: FormulaTyping
    ) -> None:
        """The checked formula as a template; its new constants join their domains."""
        if typing.new_constants:
            additions: dict[str, list[str]] = {}
            for domain, constant in typing.new_constants:
                additions.setdefault(domain, []).append(constant)
            self.signature = self.signature.with_constants(additions)
        self.templates.append(
            FormulaTemplate(
                formula, statement.weight, statement.hard, typing.variable_domains, statement.span
            )
        )

    def check_function(self, use: FunctionUse) -> None:
        """Check a function term against its declaration.

        Raises
        ------
        UndeclaredPredicateError
            If the function is not declared.
        DeclarationError
            If the name is declared as a predicate, not a function.
        ArityError
            If the number of arguments differs from the declaration's.
        """
        if not self.signature.has_predicate(use.name):
            raise UndeclaredPredicateError(
                f"function '{use.name}' is not declared",
                span=use.span,
                hint=f"declare it before its first use, e.g. 'returntype {use.name}(argtype)'",
            )
        decl = self.signature.predicate(use.name)
        if not decl.function:
            raise DeclarationError(
                f"'{use.name}' is declared as a predicate ({_shown(decl)}), not a function",
                span=use.span,
                hint=f"declare a function as 'returntype {use.name}(argtype, ...)'",
            )
        if decl.arity - 1 != use.arity:
            raise ArityError(
                f"function '{use.name}' takes {decl.arity - 1} argument"
                f"{'s' if decl.arity != 2 else ''} but is given {use.arity}",
                span=use.span,
                hint=f"it is declared as {_shown(decl)}",
            )


def _about_functions(
    error: TypeConflictError, uses: tuple[FunctionUse, ...], signature: Signature
) -> TypeConflictError:
    """Say 'the value of locOf(...)' where the message names the variable standing for it."""
    for use in uses:
        quoted = f"variable '{use.variable}'"
        if quoted in error.message:
            result = signature.predicate(use.name).domains[0]
            return TypeConflictError(
                error.message.replace(quoted, f"the value of {use.name}(...)"),
                span=error.span,
                hint=f"{use.name} returns a '{result}'",
            )
    return error


def _shown(decl: PredicateDecl) -> str:
    if decl.function:
        return f"{decl.domains[0]} {decl.name}({', '.join(decl.domains[1:])})"
    args = [f"{d}!" if i == decl.block else d for i, d in enumerate(decl.domains)]
    return f"{decl.name}({', '.join(args)})"
