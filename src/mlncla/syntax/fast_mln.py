"""Reading models of one plain formula per line without the grammar.

A learned model is what ``mlncla learn`` and Alchemy's ``learnwts`` write: declarations,
then one weighted formula per line, ``-0.31 IsA(o, Animal) => HasAffordance(o, Grasp)``,
1,414 of them for the affordance model. Parsing them through the LALR grammar costs
0.5 s (the grammar's import and its tree), more than the inference that follows. This
reader reads such a file line by line with a small tokenizer and a recursive-descent
parser of the connectives, building the statements the grammar's transformer would
build (:mod:`mlncla.syntax.mln_statements`), with the same spans.

It reads only what it is sure of: blank and ``//`` comment lines, ``t = {A, B}`` of names,
and ``[weight] formula [.]`` where the formula is made of atoms whose arguments are
names (optionally ``+x``, or one ``x!`` in a declaration), ``!``, ``^``, ``v``, ``=>``,
``<=>`` and parentheses, all on one line. Anything else -- a quantifier, an equality,
``*``, a string or integer argument, a function, ``#include``, a statement continued on
the next line, a block comment, anything malformed -- makes :func:`read_plain_statements`
answer None, and the caller parses the whole text with the grammar, whose errors and
positions are then the ones reported. (Its caller also falls back to the grammar when the
statements read here fail to build, so even a semantic error is reported by the
grammar's path.)
"""

from __future__ import annotations

import re

from mlncla.errors import SourceSpan
from mlncla.logic.formula import And, Atom, Constant, Formula, Iff, Implies, Not, Or, Term, Variable
from mlncla.syntax.mln_statements import (
    DeclarationAtom,
    DomainStatement,
    FormulaStatement,
    PlainFormulaStatement,
)
from mlncla.syntax.source import SourceText

__all__ = ["read_plain_statements"]

_NAME = r"[A-Za-z_][A-Za-z0-9_']*(?:-[A-Za-z0-9_']+)*"
# One token after optional blanks: a name, a weight (grammar/mln.lark's NUMBER, which
# reads the same text as its INT wherever INT applies), a connective or punctuation, or
# the comment that ends the line. The grammar also ignores \f and lone \r; texts with
# those are left to it.
_TOKEN = re.compile(
    rf"[ \t]*(?:(?P<n>{_NAME})"
    r"|(?P<w>-?(?:[0-9]+\.[0-9]*|\.[0-9]+|[0-9]+)(?:[eE][+-]?[0-9]+)?)"
    r"|(?P<o><=>|=>|[!^(),.+])|(?P<c>//.*))"
)
_TYPE_LINE = re.compile(
    rf"[ \t]*(?P<name>{_NAME})[ \t]*=[ \t]*\{{[ \t]*"
    rf"(?P<items>{_NAME}(?:[ \t]*,[ \t]*{_NAME})*)?[ \t]*\}}[ \t]*(?://.*)?"
)
_BLANK = re.compile(r"[ \t]*(?://.*)?")
# The line mlncla's and Alchemy's writers print most, ``-0.31 IsA(o, Animal) =>
# HasAffordance(o, Grasp)``: a weight and two atoms of simple names joined by one binary
# connective, each atom perhaps negated. Read by one match instead of the tokenizer and
# the parser (which give the same statement for it, as the tests check).
_SIMPLE_NAME = r"[A-Za-z][A-Za-z0-9_]*"
_SIMPLE_ARGS = rf"{_SIMPLE_NAME}(?:, {_SIMPLE_NAME})*"
_SIMPLE = re.compile(
    r"(-?(?:[0-9]+\.[0-9]*|\.[0-9]+|[0-9]+)(?:[eE][+-]?[0-9]+)?) "
    rf"(!?)({_SIMPLE_NAME})\(({_SIMPLE_ARGS})\) (=>|v|\^) (!?)({_SIMPLE_NAME})\(({_SIMPLE_ARGS})\)"
)
_KEYWORDS = frozenset(("exist", "forall", "logx"))  # the grammar's tokens that look like names
# Characters that end a line for str.splitlines (the error excerpts' lines) but not for
# the grammar (which counts '\n' only), or that the grammar treats specially.
_OTHER_BREAKS = re.compile("[\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029]|/\\*|\r(?!\n)")
# Parentheses and negations nested deeper, or more binary connectives in one formula (the
# grammar's tree nests one level per connective), are left to the grammar: it reads them
# or says the formula is nested too deeply.
_MAX_DEPTH = 64
_BINARY = frozenset(("^", "v", "=>", "<=>"))


class _UnsureError(Exception):
    """The line is not one this reader reads (the grammar will)."""


class _Line:
    """The tokens of one line and a recursive-descent parser of its formula.

    ``kinds`` holds "n" for a name, "w" for a number, "v" for the name ``v`` (the
    disjunction, which the grammar's lexer reads as a name nowhere in a plain formula),
    else the symbol itself, and ends with "" (the end of the line).
    """

    __slots__ = ("atoms", "depth", "kinds", "number", "path", "position", "starts", "text", "texts")

    def __init__(
        self,
        path: str,
        number: int,
        text: str,
        kinds: list[str],
        texts: list[str],
        starts: list[int],
    ) -> None:
        self.path = path
        self.number = number
        self.text = text
        self.kinds = kinds
        self.texts = texts
        self.starts = starts
        self.position = 0
        self.depth = 0
        self.atoms: list[Atom] = []

    def span(self, index: int) -> SourceSpan:
        start = self.starts[index] + 1
        return SourceSpan(self.path, self.number, start, start + len(self.texts[index]), self.text)

    def expect(self, kind: str) -> int:
        position = self.position
        if self.kinds[position] != kind:
            raise _UnsureError
        self.position = position + 1
        return position

    def connective(self, symbol: str) -> bool:
        """Whether the next token is ``symbol`` (and if so, step over it)."""
        if self.kinds[self.position] == symbol:
            self.position += 1
            return True
        return False

    # iff <- implies <- disjunction <- conjunction <- unary, binary ones left-associative,
    # n-ary ^ and v flattened unless parenthesised (as the grammar's transformer does).
    def formula(self) -> Formula | DeclarationAtom:
        node = self.implication()
        while self.connective("<=>"):
            node = Iff(_formula(node), _formula(self.implication()))
        return node

    def implication(self) -> Formula | DeclarationAtom:
        node = self.disjunction()
        while self.connective("=>"):
            node = Implies(_formula(node), _formula(self.disjunction()))
        return node

    def disjunction(self) -> Formula | DeclarationAtom:
        first = self.conjunction()
        if not self.connective("v"):
            return first
        operands = [_formula(first), _formula(self.conjunction())]
        while self.connective("v"):
            operands.append(_formula(self.conjunction()))
        return Or(tuple(operands))

    def conjunction(self) -> Formula | DeclarationAtom:
        first = self.unary()
        if not self.connective("^"):
            return first
        operands = [_formula(first), _formula(self.unary())]
        while self.connective("^"):
            operands.append(_formula(self.unary()))
        return And(tuple(operands))

    def unary(self) -> Formula | DeclarationAtom:
        self.depth += 1
        if self.depth > _MAX_DEPTH:
            raise _UnsureError
        if self.connective("!"):
            node: Formula | DeclarationAtom = Not(_formula(self.unary()))
        elif self.connective("("):
            node = _formula(self.formula())
            self.expect(")")
        else:
            node = self.atom()
        self.depth -= 1
        return node

    def atom(self) -> Atom | DeclarationAtom:
        kinds, texts = self.kinds, self.texts
        name = self.expect("n")
        self.expect("(")
        args: list[Term] = []
        block = None
        marked = False  # a '+': the grammar keeps it only outside declarations
        position = self.position
        if kinds[position] != ")":
            while True:
                plus = kinds[position] == "+"
                if plus:
                    marked = True
                    position += 1
                if kinds[position] != "n":
                    raise _UnsureError
                text = texts[position]
                span = self.span(position)
                if text[0].islower():
                    args.append(Variable(text, plus, span))
                elif plus:
                    raise _UnsureError  # '+' on a constant: the grammar's TemplateError
                else:
                    args.append(Constant(text, span))
                position += 1
                if kinds[position] == "!":
                    if block is not None:
                        raise _UnsureError
                    block = len(args) - 1
                    position += 1
                if kinds[position] != ",":
                    break
                position += 1
        self.position = position
        self.expect(")")
        span = self.span(name)
        if block is not None:
            if marked:
                raise _UnsureError
            return DeclarationAtom(texts[name], tuple(args), block, span)
        atom = Atom(texts[name], tuple(args), span)
        self.atoms.append(atom)
        return atom

    def statement(self) -> PlainFormulaStatement:
        if sum(kind in _BINARY for kind in self.kinds) > _MAX_DEPTH:
            raise _UnsureError
        weight = weight_span = None
        if self.kinds[0] == "w":
            if self.starts[1:2] == [self.starts[0] + len(self.texts[0])]:
                raise _UnsureError  # '1.5P(x)': left to the grammar's lexer
            weight = float(self.texts[0])
            if weight in (float("inf"), float("-inf")):
                raise _UnsureError
            weight_span = self.span(0)
            self.position = 1
        body = self.formula()
        hard = self.connective(".")
        if self.kinds[self.position]:
            raise _UnsureError
        if isinstance(body, DeclarationAtom):
            span = body.span
            if self.atoms:
                raise _UnsureError
        else:
            span = weight_span or _first_span(body)
        statement = FormulaStatement(weight, body, hard, span, weight_span)
        return PlainFormulaStatement(statement, tuple(self.atoms))


def _formula(node: Formula | DeclarationAtom) -> Formula:
    """A sub-formula, which a declaration atom cannot be (the grammar's error)."""
    if isinstance(node, DeclarationAtom):
        raise _UnsureError
    return node


def _first_span(node: Formula) -> SourceSpan:
    """The span of the formula's first atom (the grammar's statement position)."""
    while not isinstance(node, Atom):
        match node:
            case Not(operand):
                node = operand
            case And(operands) | Or(operands):
                node = operands[0]
            case Implies(left, _) | Iff(left, _):
                node = left
            case _:
                raise _UnsureError
    if node.span is None:
        raise _UnsureError
    return node.span


def _tokens(line: str) -> tuple[list[str], list[str], list[int]] | None:
    """The kinds, texts and (0-based) starts of the tokens (see :class:`_Line`); None at
    a character no token starts with, or at a name the grammar reads as a keyword."""
    kinds: list[str] = []
    texts: list[str] = []
    starts: list[int] = []
    line = line.rstrip(" \t")
    position, end = 0, len(line)
    match = _TOKEN.match
    while position < end:
        found = match(line, position)
        if found is None:
            return None
        kind = found.lastgroup
        if kind == "c":
            break
        assert kind is not None
        value = found.group(kind)
        starts.append(found.start(kind))
        if kind == "o":
            kind = value
        elif kind == "n" and len(value) < 7:
            if value == "v":
                kind = "v"
            elif value.lower() in _KEYWORDS:
                return None
        kinds.append(kind)
        texts.append(value)
        position = found.end()
    kinds.append("")
    return kinds, texts, starts


def _simple_atom(
    path: str, number: int, line_text: str, found: re.Match[str], group: int
) -> Atom | None:
    """The atom of groups ``group`` (name) and ``group + 1`` (arguments) of ``_SIMPLE``."""
    name = found.group(group)
    if name == "v" or name.lower() in _KEYWORDS:
        return None
    args: list[Term] = []
    column = found.start(group + 1) + 1
    for text in found.group(group + 1).split(", "):
        if text == "v" or text.lower() in _KEYWORDS:
            return None
        span = SourceSpan(path, number, column, column + len(text), line_text)
        args.append(Variable(text, False, span) if text[0].islower() else Constant(text, span))
        column += len(text) + 2
    start = found.start(group) + 1
    return Atom(name, tuple(args), SourceSpan(path, number, start, start + len(name), line_text))


def _simple(path: str, number: int, line: str, line_text: str) -> PlainFormulaStatement | None:
    """The statement of a line of the ``_SIMPLE`` shape, or None for any other line."""
    found = _SIMPLE.fullmatch(line)
    if found is None:
        return None
    weight = float(found.group(1))
    left = _simple_atom(path, number, line_text, found, 3)
    right = _simple_atom(path, number, line_text, found, 7)
    if left is None or right is None or weight in (float("inf"), float("-inf")):
        return None
    first: Formula = Not(left) if found.group(2) else left
    second: Formula = Not(right) if found.group(6) else right
    connective = found.group(5)
    body: Formula = (
        Implies(first, second)
        if connective == "=>"
        else Or((first, second))
        if connective == "v"
        else And((first, second))
    )
    span = SourceSpan(path, number, 1, 1 + len(found.group(1)), line_text)
    statement = FormulaStatement(weight, body, False, span, span)
    return PlainFormulaStatement(statement, (left, right))


def read_plain_statements(source: SourceText) -> list[object] | None:
    """The statements of ``source``, or None if the grammar must read it.

    >>> text = "p = {A, B}\\nS(p)\\n// learned\\n1.5 !S(x) v S(A)\\n"
    >>> [type(s).__name__ for s in read_plain_statements(SourceText(text))]
    ['DomainStatement', 'PlainFormulaStatement', 'PlainFormulaStatement']
    >>> read_plain_statements(SourceText("EXIST x S(x)")) is None
    True
    """
    text = source.text
    if _OTHER_BREAKS.search(text):
        return None
    path = source.path
    lines = text.split("\n")
    shown = source.lines
    statements: list[object] = []
    for number, raw in enumerate(lines, 1):
        line = raw[:-1] if raw.endswith("\r") else raw
        if _BLANK.fullmatch(line):
            continue
        line_text = shown[number - 1] if number <= len(shown) else ""
        if "=" in line and "=>" not in line:
            found = _TYPE_LINE.fullmatch(line)
            if found is None:
                return None
            name = found["name"]
            items = re.split(r"[ \t]*,[ \t]*", found["items"]) if found["items"] else []
            if any(item.lower() in _KEYWORDS for item in (name, *items)):
                return None
            column = found.start("name") + 1
            span = SourceSpan(path, number, column, column + len(name), line_text)
            statements.append(DomainStatement(name, tuple(dict.fromkeys(items)), span))
            continue
        simple = _simple(path, number, line, line_text)
        if simple is not None:
            statements.append(simple)
            continue
        tokens = _tokens(line)
        if tokens is None:
            return None
        try:
            statements.append(_Line(path, number, line_text, *tokens).statement())
        except _UnsureError:
            return None
    return statements
