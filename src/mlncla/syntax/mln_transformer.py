"""lark parse tree of a ``.mln`` file -> statements with formula trees (no semantics yet).

Whether ``Smokes(person)`` declares a predicate or states a unit formula depends on what
was declared before it, so that decision is left to :mod:`mlncla.syntax.mln_parser`.
"""

from __future__ import annotations

from dataclasses import dataclass

from lark import Token, Transformer

from mlncla.errors import MlnSyntaxError, SourceSpan, TemplateError, UnsupportedSyntaxError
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
from mlncla.syntax.functions import FunctionTerms, FunctionUse, is_placeholder
from mlncla.syntax.mln_statements import (
    DeclarationAtom,
    FormulaStatement,
    FunctionStatement,
    IncludeStatement,
    TypeStatement,
    canonical_integer,
)
from mlncla.syntax.signs import STAR
from mlncla.syntax.source import SourceText

__all__ = [
    "DeclarationAtom",
    "FormulaStatement",
    "FunctionStatement",
    "IncludeStatement",
    "MlnTransformer",
    "TypeStatement",
    "canonical_integer",
]


@dataclass(frozen=True, slots=True)
class _Paren:
    """A parenthesised sub-formula: kept apart so that ``(a ^ b) ^ c`` is not flattened."""

    formula: Formula


@dataclass(frozen=True, slots=True)
class _Arg:
    term: Term
    plus: Token | None
    bang: Token | None


def _strip(node: object) -> Formula:
    if isinstance(node, _Paren):
        return node.formula
    if isinstance(node, DeclarationAtom):
        raise MlnSyntaxError(
            f"'!' after an argument of {node.predicate} marks an exactly-one block, which "
            "only a predicate declaration may have",
            span=node.span,
            hint="write the negation before the atom: '!P(x)'",
        )
    assert not isinstance(node, Token | _Arg)
    return node  # type: ignore[return-value]


class MlnTransformer(Transformer[Token, list[object]]):
    """Builds statements; formula nodes carry spans of the tokens they came from.

    Each public method is the callback of the grammar rule of the same name (lark calls
    it with the rule's transformed children), so they are not documented one by one.
    """

    def __init__(self, source: SourceText) -> None:
        super().__init__()
        self.source = source
        self.functions = FunctionTerms()

    def _span(self, token: Token) -> SourceSpan:
        return self.source.token_span(token)

    # -- statements ----------------------------------------------------------------------
    def start(self, children: list[object]) -> list[object]:
        return children

    def include(self, children: list[Token]) -> IncludeStatement:
        keyword, path = children
        return IncludeStatement(str(path)[1:-1], self._span(keyword))

    def type_decl(self, children: list[Token | None]) -> TypeStatement:
        name = children[0]
        assert name is not None
        items = tuple(c for c in children[2:] if c is not None)
        return TypeStatement(str(name), items, self._span(name))

    def function_decl(self, children: list[Token | None]) -> FunctionStatement:
        result, name, *types = (c for c in children if c is not None)
        return FunctionStatement(
            str(result),
            str(name),
            tuple(str(t) for t in types),
            self._span(result),
            tuple(self._span(t) for t in types),
        )

    def weight(self, children: list[object]) -> tuple[float, SourceSpan]:
        (token,) = children
        assert isinstance(token, Token)
        if token.type == "LOGX":
            raise UnsupportedSyntaxError(
                f"probabilities instead of weights ('{token}') are not supported",
                span=self._span(token),
                hint="give the weight as a number (the log-odds)",
            )
        value = float(token)
        if value in (float("inf"), float("-inf")):
            raise MlnSyntaxError(
                f"weight '{_shorten(token)}' is too large for a float64 (it reads as {value})",
                span=self._span(token),
                hint="write a finite weight (|w| < 1.8e308), or make the formula hard with '.'",
            )
        return value, self._span(token)

    def utility(self, children: list[Token]) -> None:
        first, colon, second = children
        raise UnsupportedSyntaxError(
            f"decision-theoretic utilities ('{first}{colon}{second}', from Alchemy's Markov "
            "logic decision networks) are not supported",
            span=self._span(first),
            hint="give the formula a weight only",
        )

    def indivisible(self, children: list[object]) -> Formula:
        return _strip(children[0])

    def formula_stmt(self, children: list[object]) -> FormulaStatement:
        weight, body, numeric, fullstop = children
        if isinstance(numeric, Token):
            raise UnsupportedSyntaxError(
                f"numeric features ('{_shorten(numeric)}', from hybrid MLNs in Alchemy) are "
                "not supported",
                span=self._span(numeric),
                hint="mlncla reads Boolean formulas only: drop the numeric factor or "
                "discretise the quantity into predicates",
            )
        node = body.formula if isinstance(body, _Paren) else body
        uses: tuple[FunctionUse, ...] = ()
        if not isinstance(node, DeclarationAtom):
            node, uses = self.functions.finish(_strip(node))
        span = _first_span(node)
        weight_span = None
        value = None
        if weight is not None:
            assert isinstance(weight, tuple)
            value, weight_span = weight
            span = weight_span
        return FormulaStatement(value, node, fullstop is not None, span, weight_span, uses)

    # -- connectives ---------------------------------------------------------------------
    def negation(self, children: list[object]) -> Formula:
        return Not(_strip(children[1]))

    def sign_expansion(self, children: list[object]) -> Formula | DeclarationAtom:
        star, operand = children
        assert isinstance(star, Token)
        if isinstance(operand, DeclarationAtom):
            return DeclarationAtom(
                STAR + operand.predicate, operand.args, operand.block, operand.span
            )
        if not isinstance(operand, Atom) or operand.predicate.startswith(STAR):
            raise MlnSyntaxError(
                "'*' (sign expansion) applies to an atom, as in '*Smokes(x)'",
                span=self._span(star),
                hint="put the '*' right before a predicate",
            )
        return Atom(STAR + operand.predicate, operand.args, operand.span)

    def conj(self, children: list[object]) -> Formula:
        left, right = children
        head = left.operands if isinstance(left, And) else (_strip(left),)
        return And((*head, _strip(right)))

    def disj(self, children: list[object]) -> Formula:
        left, right = children
        head = left.operands if isinstance(left, Or) else (_strip(left),)
        return Or((*head, _strip(right)))

    def implies(self, children: list[object]) -> Formula:
        return Implies(_strip(children[0]), _strip(children[1]))

    def iff(self, children: list[object]) -> Formula:
        return Iff(_strip(children[0]), _strip(children[1]))

    def paren(self, children: list[object]) -> _Paren:
        return _Paren(_strip(children[0]))

    def quantified(self, children: list[object]) -> Formula:
        keyword = children[0]
        names = tuple(str(c) for c in children[1:-1])
        body = self.functions.bind(names, _strip(children[-1]))
        for token in children[1:-1]:
            assert isinstance(token, Token)
            self._not_a_keyword(str(token), self._span(token))
            if not token[0].islower():
                raise MlnSyntaxError(
                    f"quantified variable '{token}' must start with a lower-case letter",
                    span=self._span(token),
                )
        return Exists(names, body) if str(keyword).lower() == "exist" else Forall(names, body)

    # -- atoms and terms -----------------------------------------------------------------
    def atom(self, children: list[object]) -> Atom | DeclarationAtom:
        name = children[0]
        assert isinstance(name, Token)
        args = [c for c in children[1:] if isinstance(c, _Arg)]
        span = self._span(name)
        blocks = [i for i, a in enumerate(args) if a.bang is not None]
        if blocks:
            if len(blocks) > 1:
                bang = args[blocks[1]].bang
                assert bang is not None
                raise UnsupportedSyntaxError(
                    "more than one '!' (exactly-one block) in a predicate declaration",
                    span=self._span(bang),
                    hint="mark one argument with '!'",
                )
            return DeclarationAtom(str(name), tuple(a.term for a in args), blocks[0], span)
        terms: list[Term] = []
        for a in args:
            if a.plus is not None:
                if is_placeholder(a.term):
                    raise TemplateError(
                        "'+' marks a variable, but it is given a function term",
                        span=self._span(a.plus),
                        hint="remove the '+', or use a variable",
                    )
                if not isinstance(a.term, Variable):
                    raise TemplateError(
                        f"'+' marks a variable, but '{a.term.name}' is a constant",
                        span=self._span(a.plus),
                        hint="remove the '+', or use a variable",
                    )
                terms.append(Variable(a.term.name, True, a.term.span))
            else:
                terms.append(a.term)
        return Atom(str(name), tuple(terms), span)

    def arg(self, children: list[object]) -> _Arg:
        plus, term, bang = children
        assert isinstance(term, Variable | Constant)
        return _Arg(
            term,
            plus if isinstance(plus, Token) else None,
            bang if isinstance(bang, Token) else None,
        )

    def equality(self, children: list[object]) -> Formula:
        left, op, right = children
        assert isinstance(op, Token)
        if isinstance(left, Atom | DeclarationAtom):
            left = self._atom_as_term(left)
        assert isinstance(left, Variable | Constant) and isinstance(right, Variable | Constant)
        eq = Equals(left, right, self._span(op))
        return Not(eq) if op.type == "NOT_EQUALS" else eq

    @staticmethod
    def _not_a_keyword(name: str, span: SourceSpan | None) -> None:
        if name.lower() in ("exist", "forall"):
            raise MlnSyntaxError(
                f"'{name}' is a keyword (EXIST/FORALL, in any case), so it cannot name a variable",
                span=span,
                hint="rename the variable",
            )

    def _atom_as_term(self, atom: Atom | DeclarationAtom) -> Term:
        """The left side of '=', read as an atom by the grammar: a name or a function term."""
        if isinstance(atom, DeclarationAtom):
            raise MlnSyntaxError(
                "'!' after an argument marks an exactly-one block, which only a predicate "
                "declaration may have",
                span=atom.span,
            )
        for term in atom.args:
            if isinstance(term, Variable) and term.plus:
                raise TemplateError(
                    f"'+{term.name}' inside a function term",
                    span=term.span,
                    hint="'+' marks arguments of predicates only",
                )
        if atom.args:
            return self.functions.term(atom.predicate, atom.args, atom.span)
        name = atom.predicate
        if name[0].islower():
            self._not_a_keyword(name, atom.span)
            return Variable(name, False, atom.span)
        return Constant(name, atom.span)

    def name_term(self, children: list[Token]) -> Term:
        (token,) = children
        span = self._span(token)
        if token[0].islower():
            self._not_a_keyword(str(token), span)
        return (
            Variable(str(token), False, span) if token[0].islower() else Constant(str(token), span)
        )

    def string_term(self, children: list[Token]) -> Term:
        (token,) = children
        return Constant(str(token)[1:-1], self._span(token))

    def int_term(self, children: list[Token]) -> Term:
        (token,) = children
        return Constant(canonical_integer(str(token)), self._span(token))

    def function_term(self, children: list[object]) -> Term:
        name = children[0]
        assert isinstance(name, Token)
        args = tuple(c for c in children[1:] if isinstance(c, Variable | Constant))
        return self.functions.term(str(name), args, self._span(name))


def _shorten(text: str, limit: int = 40) -> str:
    return text if len(text) <= limit else f"{text[: limit - 3]}..."


def _first_span(node: Formula | DeclarationAtom) -> SourceSpan:
    match node:
        case DeclarationAtom(span=span) | Atom(span=span) if span is not None:
            return span
        case Equals(left=left, span=span):
            if left.span is not None:
                return left.span
            assert span is not None
            return span
        case Not(operand):
            return _first_span(operand)
        case And(operands) | Or(operands):
            return _first_span(operands[0])
        case Implies(left, _) | Iff(left, _):
            return _first_span(left)
        case Exists(_, body) | Forall(_, body):
            return _first_span(body)
    raise AssertionError(f"no position for {node!r}")
