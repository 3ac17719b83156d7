"""Unparenthesised connective chains parse as Alchemy's precedence table says.

A small precedence-climbing parser written here is the reference: ``!`` > ``^`` > ``v`` >
``=>`` > ``<=>``, binary connectives left-associative, a chain ``a ^ b ^ c`` flattened into
one n-ary ``And`` (likewise ``v``), and a quantifier's scope running to the end.
"""

from __future__ import annotations

from dataclasses import dataclass

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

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
    Variable,
)
from mlncla.syntax.mln_parser import parse_mln

HEADER = "t = {K, L}\nT(t)\n" + "".join(f"{name}\n" for name in "PQRSABC")
BINARY = {"<=>": 1, "=>": 2, "v": 3, "^": 4}


@dataclass(frozen=True)
class Operand:
    text: str
    formula: Formula


@dataclass(frozen=True)
class Quantifier:
    keyword: str
    names: tuple[str, ...]


Token = str | Operand | Quantifier  # a str is "!" or a binary connective


class Reference:
    """Precedence climbing over a token list (no parentheses in the input)."""

    def __init__(self, tokens: list[Token]) -> None:
        self.tokens = tokens
        self.pos = 0

    def parse(self) -> Formula:
        result = self.expression(1)
        assert self.pos == len(self.tokens)
        return result

    def expression(self, min_level: int) -> Formula:
        left = self.unary()
        chain: str | None = None  # the connective of the n-ary node built at this level
        while self.pos < len(self.tokens):
            op = self.tokens[self.pos]
            if not (isinstance(op, str) and op in BINARY and BINARY[op] >= min_level):
                break
            self.pos += 1
            right = self.expression(BINARY[op] + 1)  # +1: left-associative
            if op == chain and isinstance(left, And | Or):
                left = type(left)((*left.operands, right))
            elif op == "^":
                left = And((left, right))
            elif op == "v":
                left = Or((left, right))
            elif op == "=>":
                left = Implies(left, right)
            else:
                left = Iff(left, right)
            chain = op
        return left

    def unary(self) -> Formula:
        token = self.tokens[self.pos]
        self.pos += 1
        if token == "!":
            return Not(self.unary())
        if isinstance(token, Quantifier):
            body = self.expression(1)  # as far right as possible
            kind = Exists if token.keyword.lower() == "exist" else Forall
            return kind(token.names, body)
        assert isinstance(token, Operand)
        return token.formula


def _text(tokens: list[Token], breaks: list[bool]) -> str:
    parts: list[str] = []
    for i, token in enumerate(tokens):
        if isinstance(token, Operand):
            parts.append(token.text)
        elif isinstance(token, Quantifier):
            parts.append(f"{token.keyword} {','.join(token.names)}")
        else:
            parts.append(token)
        # A newline right after a binary connective continues the formula.
        parts.append("\n" if token in BINARY and breaks[i % len(breaks)] else " ")
    return "".join(parts).strip()


K, L = Constant("K"), Constant("L")
_PLAIN = [Operand(n, Atom(n, ())) for n in "PQRS"] + [
    Operand("P()", Atom("P", ())),
    Operand("T(K)", Atom("T", (K,))),
    Operand("K = L", Equals(K, L)),
    Operand("K != K", Not(Equals(K, K))),
]


@st.composite
def sequences(draw: st.DrawFn) -> list[Token]:
    tokens: list[Token] = []
    bound: list[str] = []
    for i in range(draw(st.integers(1, 7))):
        if i:
            tokens.append(draw(st.sampled_from(list(BINARY))))
        for _ in range(draw(st.integers(0, 3))):
            if draw(st.integers(0, 3)) == 0:
                count = draw(st.integers(1, 2))
                names = tuple(f"x{len(bound) + k}" for k in range(count))
                bound += names
                keyword = draw(st.sampled_from(["EXIST", "FORALL", "Exist", "forall"]))
                tokens.append(Quantifier(keyword, names))
            else:
                tokens.append("!")
        scoped = [Operand(f"T({n})", Atom("T", (Variable(n),))) for n in bound]
        tokens.append(draw(st.sampled_from(_PLAIN + scoped)))
    return tokens


def _parse(text: str) -> Formula:
    return parse_mln(HEADER + text).templates[0].formula


@settings(max_examples=300, deadline=None)
@given(
    sequences(),
    st.lists(st.booleans(), min_size=1, max_size=4),
    st.sampled_from(["{}", "1.5 {}", "{}."]),
)
@example([Operand("K = L", Equals(K, L)), "^", *_PLAIN[:1]], [False], "{}")
def test_unparenthesised_chains_follow_the_precedence_table(
    tokens: list[Token], breaks: list[bool], line: str
) -> None:
    expected = Reference(tokens).parse()
    assert _parse(line.format(_text(tokens, breaks))) == expected


def _atoms(names: str) -> list[Atom]:
    return [Atom(n, ()) for n in names]


a, b, c = _atoms("ABC")
d = Atom("P", ())


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("A v B ^ C", Or((a, And((b, c))))),
        ("A ^ B v C", Or((And((a, b)), c))),
        ("A => B => C", Implies(Implies(a, b), c)),
        ("A <=> B <=> C", Iff(Iff(a, b), c)),
        ("A => B <=> C => P", Iff(Implies(a, b), Implies(c, d))),
        ("A v B => C", Implies(Or((a, b)), c)),
        ("!A ^ B", And((Not(a), b))),
        ("!!A v B", Or((Not(Not(a)), b))),
        ("A ^ B ^ C", And((a, b, c))),
        ("(A ^ B) ^ C", And((And((a, b)), c))),
        ("A ^ (B ^ C)", And((a, And((b, c))))),
        ("A v B v C ^ P", Or((a, b, And((c, d))))),
        ("A ^ B v C ^ P v A", Or((And((a, b)), And((c, d)), a))),
        ("!K = L ^ A", And((Not(Equals(K, L)), a))),
        ("A ^ EXIST x T(x) v B", And((a, Exists(("x",), Or((Atom("T", (Variable("x"),)), b)))))),
        ("!FORALL x T(x) => A", Not(Forall(("x",), Implies(Atom("T", (Variable("x"),)), a)))),
    ],
)
def test_hand_written_precedence(text: str, expected: Formula) -> None:
    assert _parse(text) == expected


def test_reference_parser_agrees_with_the_hand_written_cases() -> None:
    # Guards the reference itself: the property above is only as good as it is.
    tokens: list[Token] = [Operand("A", a), "v", Operand("B", b), "^", "!", Operand("C", c)]
    assert Reference(tokens).parse() == Or((a, And((b, Not(c)))))
    tokens = [Operand("A", a), "=>", Operand("B", b), "=>", Operand("C", c)]
    assert Reference(tokens).parse() == Implies(Implies(a, b), c)
