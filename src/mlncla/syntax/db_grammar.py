"""The grammar's reading of evidence databases (grammar/db.lark, lark's LALR parser).

:mod:`mlncla.syntax.db_parser` reads the plain lines itself (:mod:`mlncla.syntax.fast_db`)
and comes here, importing lark, only for the others and for the errors.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from functools import lru_cache

from lark import Lark, Token, Transformer
from lark.exceptions import UnexpectedInput, VisitError

from mlncla.errors import MlnclaError, MlnSyntaxError, SourceSpan, UnsupportedSyntaxError
from mlncla.model.evidence import Database, GroundLiteral, Truth
from mlncla.syntax.mln_transformer import canonical_integer
from mlncla.syntax.model_cache import grammar_cache
from mlncla.syntax.source import SourceText, syntax_error

__all__ = ["parse_lines_with_grammar", "parse_with_grammar"]

_MARKS = {None: Truth.TRUE, "!": Truth.FALSE, "?": Truth.UNKNOWN}


@lru_cache(maxsize=1)
def _parser() -> Lark:
    return Lark.open_from_package(
        "mlncla.syntax",
        "grammar/db.lark",
        parser="lalr",
        maybe_placeholders=True,
        cache=grammar_cache("db"),
    )


@dataclass(frozen=True, slots=True)
class _FunctionTerm:
    name: str
    args: tuple[str, ...]
    span: SourceSpan


def _no_function_terms(children: Iterable[object]) -> tuple[str, ...]:
    args = list(children)
    for arg in args:
        if isinstance(arg, _FunctionTerm):
            raise UnsupportedSyntaxError(
                f"function terms inside evidence atoms ('{arg.name}(...)') are not supported",
                span=arg.span,
                hint=f"give the function's value on its own line ('Value = {arg.name}(...)') "
                "and use the value in the atom",
            )
    return tuple(a for a in args if isinstance(a, str))


class _DatabaseTransformer(Transformer[Token, Database]):
    def __init__(self, source: SourceText) -> None:
        super().__init__()
        self.source = source

    def start(self, children: list[GroundLiteral]) -> Database:
        return Database(tuple(children), self.source.path)

    def literal(self, children: list[object]) -> GroundLiteral:
        mark, atom = children
        assert isinstance(atom, tuple)
        name, args, span = atom
        if isinstance(mark, Token):
            span = self.source.token_span(mark)
        return GroundLiteral(name, args, _MARKS[str(mark) if mark is not None else None], span)

    def function_value(self, children: list[object]) -> GroundLiteral:
        mark, value, _, term = children
        assert isinstance(term, str | _FunctionTerm)
        if isinstance(value, Token):
            value_span = self.source.token_span(value)
            value = str(value)[1:-1] if value.type == "STRING" else canonical_integer(str(value))
        else:
            assert isinstance(value, tuple)
            name, args, value_span = value
            if args:
                shown = f"{name}({', '.join(args)})"
                raise MlnSyntaxError(
                    f"a function value is written value first: '{term} = {shown}'"
                    if isinstance(term, str)
                    else f"the left side of '= {term.name}(...)' must be a constant, not {shown}",
                    span=value_span,
                    hint="Alchemy's form: 'Kitchen = locOf(R2)'",
                )
            value = self._constant(name, value_span)
        if isinstance(term, str):
            raise MlnSyntaxError(
                f"'{value} = {term}' compares two constants; a function value is written "
                "'Value = function(Args)'",
                span=value_span,
                hint="Alchemy's form: 'Kitchen = locOf(R2)'",
            )
        truth = _MARKS[str(mark) if mark is not None else None]
        span = self.source.token_span(mark) if isinstance(mark, Token) else value_span
        return GroundLiteral(term.name, (value, *term.args), truth, span, function=True)

    def soft_literal(self, children: list[object]) -> None:
        number = children[0]
        assert isinstance(number, Token)
        raise UnsupportedSyntaxError(
            f"soft evidence (a probability or weight '{number}' before a ground atom) "
            "is not supported",
            span=self.source.token_span(number),
            hint="give the atom as true, false ('!') or unknown ('?')",
        )

    def atom(self, children: list[object]) -> tuple[str, tuple[str, ...], SourceSpan]:
        name = children[0]
        assert isinstance(name, Token)
        args = _no_function_terms(c for c in children[1:] if c is not None)
        return str(name), args, self.source.token_span(name)

    def name_term(self, children: list[Token]) -> str:
        (token,) = children
        return self._constant(str(token), self.source.token_span(token))

    def _constant(self, name: str, span: SourceSpan) -> str:
        if name[0].islower():
            raise MlnSyntaxError(
                f"'{name}' starts with a lower-case letter, so it reads as a variable; "
                "evidence takes constants",
                span=span,
                hint=f"capitalise it ('{name[0].upper()}{name[1:]}') or quote it (\"{name}\")",
            )
        return name

    def string_term(self, children: list[Token]) -> str:
        return str(children[0])[1:-1]

    def int_term(self, children: list[Token]) -> str:
        return canonical_integer(str(children[0]))

    def function_term(self, children: list[object]) -> _FunctionTerm:
        name = children[0]
        assert isinstance(name, Token)
        args = _no_function_terms(c for c in children[1:] if c is not None)
        return _FunctionTerm(str(name), args, self.source.token_span(name))


def parse_with_grammar(source: SourceText) -> Database:
    """The database the grammar reads in ``source``."""
    try:
        tree = _parser().parse(source.text)
    except UnexpectedInput as exc:
        raise syntax_error(source, exc) from None
    try:
        return _DatabaseTransformer(source).transform(tree)
    except VisitError as exc:
        if isinstance(exc.orig_exc, MlnclaError):
            raise exc.orig_exc from None
        raise


def parse_lines_with_grammar(source: SourceText, lines: str) -> tuple[GroundLiteral, ...] | None:
    """The literals the grammar reads in ``lines``: the text of ``source`` with the lines
    read already made blank (so tokens keep their lines and columns); None if it is not
    valid, for the caller to read the whole file and report the file's first error."""
    try:
        tree = _parser().parse(lines)
        return _DatabaseTransformer(source).transform(tree).literals
    except (UnexpectedInput, VisitError, MlnclaError):
        return None
