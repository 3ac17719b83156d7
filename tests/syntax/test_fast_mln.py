"""The plain-line model reader gives the grammar's models, spans and errors.

``mlncla.syntax.parse_mln`` reads files of plain lines itself (:mod:`mlncla.syntax.fast_mln`)
and the rest with the grammar; ``mln_parser.parse_mln`` is the grammar alone, the oracle
here. Models are compared field by field, spans included (they take no part in ``==``).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from mlncla.errors import MlnclaError
from mlncla.model.mln import MLN
from mlncla.syntax import mln_parser, parse_mln
from mlncla.syntax.fast_mln import read_plain_statements
from mlncla.syntax.model_files import parse_plain
from mlncla.syntax.printer import format_mln
from mlncla.syntax.source import SourceText
from tests.conftest import GOLDEN, SHARED

ROOT = Path(__file__).parents[2]
MLN_FILES = sorted(
    {
        *(ROOT / "src" / "mlncla" / "datasets").rglob("*.mln"),
        *GOLDEN.rglob("*.mln"),
        *(Path(__file__).parent / "fuzz_corpus").glob("*.mln"),
        *((SHARED / "conformance").rglob("*.mln") if SHARED.is_dir() else ()),
    }
)
AFFORDANCE = ROOT / "src" / "mlncla" / "datasets" / "zhu2014" / "affordance.mln"


def _fields(value: object) -> object:
    """Everything a value holds, spans included, as nested tuples (for ==)."""
    if isinstance(value, MLN):
        return (
            _fields(value.signature),
            _fields(value.templates),
            _fields(value.formulas),
            value.weights.tolist(),
            value.hard.tolist(),
        )
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = dataclasses.fields(value)
        return (type(value).__name__, *(_fields(getattr(value, f.name)) for f in fields))
    if isinstance(value, tuple | list):
        return tuple(_fields(item) for item in value)
    if hasattr(value, "__slots__") and not isinstance(value, str | np.ndarray):
        slots = type(value).__slots__
        return (type(value).__name__, *(_fields(getattr(value, name)) for name in slots))
    return value


def _outcome(read: object, text: str, path: str) -> object:
    """The model's fields, or the error's class, full text and span."""
    try:
        mln = read(text, path=path)  # type: ignore[operator]
    except MlnclaError as error:
        return type(error), str(error), error.span
    assert isinstance(mln, MLN)
    return _fields(mln)


def _same(text: str, path: str = "m.mln") -> None:
    assert _outcome(parse_mln, text, path) == _outcome(mln_parser.parse_mln, text, path)


def _learned(weights_seed: int) -> str:
    """The affordance model as ``mlncla learn`` writes it: one weighted formula per line."""
    mln = mln_parser.parse_mln(AFFORDANCE.read_text())
    weights = np.random.default_rng(weights_seed).normal(size=len(mln))
    return format_mln(mln.with_weights(weights), expand=True)


def test_the_repository_has_models_to_compare() -> None:
    assert len(MLN_FILES) >= 40


def _file_id(path: Path) -> str:
    base = ROOT if path.is_relative_to(ROOT) else SHARED.parent
    return str(path.relative_to(base))


@pytest.mark.parametrize("path", MLN_FILES, ids=[_file_id(p) for p in MLN_FILES])
def test_every_model_file_reads_as_the_grammar_reads_it(path: Path) -> None:
    _same(path.read_text(encoding="utf-8"), str(path))


def test_learned_and_bundled_models_are_read_without_the_grammar() -> None:
    learned = _learned(0)
    assert learned.count("\n") > 1400
    for text in (learned, AFFORDANCE.read_text()):
        assert read_plain_statements(SourceText(text)) is not None
    _same(learned, "learned.mln")
    head = "\n".join(learned.split("\n")[:100]) + "\n"
    _same(head.replace("\n", "\r\n"), "learned.mln")
    assert parse_plain(SourceText(head)) is not None


MALFORMED = [
    "p = {A}\nS(p)\n1 S(x\n",
    "p = {A}\nS(p)\n1 S(x))\n",
    "p = {A}\nS(p)\n1 S(x,)\n",
    "p = {A}\nS(p)\n1 S(x) S(x)\n",
    "p = {A}\nS(p)\n1 S(x) v\n",  # continued on a next line that is not there
    "p = {A}\nS(p)\n1 S(x) ^ ^ S(x)\n",
    "p = {A}\nS(p)\n1.5 S(x).\n",  # a weight on a hard formula
    "p = {A}\nS(p)\n1 T(x)\n",  # undeclared
    "p = {A}\nS(p)\n1 S(x, y)\n",  # arity
    "p = {A}\nq = {B}\nS(p)\nR(q)\n1 S(x) => R(x)\n",  # type conflict
    "p = {A}\nS(p)\n1 S(B)\n",  # outside a declared domain
    "p = {A}\nS(p)\n1 S(+A)\n",
    "p = {A}\nS(p)\n1 S(x!)\n",  # a block outside a declaration
    "p = {A}\nS(p!, p!)\n",
    "p = {A}\nS(p)\n1 !S(x!)\n",
    "p = {A}\nS(p)\n1 S(exist)\n",
    "p = {A}\nS(p)\n1e999 S(x)\n",
    "p = {A}\nS(p)\nlogx(0.5) S(x)\n",
    "p = {A}\nS(p)\n1 S(x) => Q(x) // Q undeclared\n",
    "p = {A}\nS(p)\n1 S(x) => Exist(x)\n",
    "p = {A}\nS(p)\n1 S(x) => S(forall)\n",
    "p = {A}\nS(p)\n1 S(x) => S(B)\n",
    "p = {A,\nS(p)\n",
    "p = {A} B\n",
    "S(p)\n1 S(x) /\n",
    "S(p)\n1 S(x) * 2\n",
    "S(p)\n1 (S(x)\n",
    "S(p)\n1 S(x) <= S(x)\n",
    "S(p)\n1 S(x)\x0bS(x)\n",
    "S(p)\n1 S(x)\rS(x)\n",
    "S(p)\n1 S(x)\n\u2028\n",
    "S(p)\n/* open\n1 S(x)\n",
    "S(p)\n1 " + " ^ ".join(["S(x)"] * 2000) + "\n",  # the grammar: nested too deeply
    "S(p)\n1 " + "!" * 2000 + "S(x)\n",
]
UNUSUAL = [
    "",
    "\n\n// only comments\n",
    "p = {}\n",
    "p = {A, B, A}\np = {C}\nS(p)\n",
    "\tp\t=\t{ A ,B }  // spaced\nS( p )\n 2  S( x )  .\n",  # '2 ... .' is a weight on a hard one
    "p = {A}\nS(p)\nS(x) .\n",
    "p = {A}\nS(p)\nR(p)\n-0.5 !S(x) v R(x) ^ !!S(A) => (R(x) <=> S(x)) <=> R(A)\n",
    "p = {A}\nS(p)\nR(p)\n1 (S(x) ^ R(x)) ^ S(x)\n1 S(x) ^ (R(x) ^ S(x))\n1 ((S(x)))\n",
    "p = {A}\nS(p)\nR(p)\n1 S(x) v R(x) v (S(x) v R(x)) => S(x) => R(x)\n",
    "p = {A}\nS(p)\nR(p)\n.5 S(x)\n5. S(x)\n1e3 R(x)\n-2E-1 R(A)\n3 R(_c)\n",
    "p = {A}\nS(p)\n1 S(+x)\n1 !S(+y) v S(A)\n",
    "p = {A}\nS(p)\nR(p)\n1 S(v)\n",  # 'v' as a variable
    # the one-match shape: each connective, negations, then near misses of it
    "p = {A}\nS(p)\nR(p, p)\n1 !S(x) ^ !R(A, x)\n2e1 S(x) v R(x, y)\n-.5 S(A) => !R(x, A)\n",
    "p = {A}\nS(p)\nR(p, p)\n1 S(x) => R(x,y)\n1 S(x) => R(x, y) // c\n1  S(x) => S(x)\n",
    "p = {A}\nS(p)\nR(p, p)\n1 S(v) => R(x, v)\n1 S(x) v R(v, v)\n",
    "o = {Obj-1, B'}\nHas-Size(o)\n1 Has-Size(Obj-1)\n1 Has-Size(x')\n",
    "Outcome(throw, face!)\nP()\n1 P() => Outcome(t, F)\n",
    "Outcome(throw, face!)\nOutcome(throw, face!)\n",
    "S(p)\nS(p)\n1 S(x)\n",  # declared, then a unit formula
    "S(p)\n1 S(x) // comment => here\n2 S(y)// no space\n",
    "S(p)\n1 S(x)\r\n\r\n2 S(y)\r\n",
    "\ufeffS(p)\n1 S(x)\n",
    "S(p)\nT(p)\n1 EXIST y T(y) ^ S(x)\n1 S(x)\n",  # one line for the grammar: all of it
    "S(p)\n1 S(x) =>\n  S(x)\n",  # continued
    '#include "missing.mln"\n',
    # read by the grammar although the plain reader leaves them to it
    "p = {A}\nS(p)\n1 S(x) vS(x)\n",
    "p = {A}\nS(p)\n1.5S(x)\n",
    "p = {A}\nS(p)\n+1 S(x)\n",
    "p = {exist}\n",
    "S(p)\nS(p) v S(p)\n",
    "S(p)\n1 " + "(" * 300 + "S(x)" + ")" * 300 + "\n",
]


@pytest.mark.parametrize("text", MALFORMED + UNUSUAL)
def test_malformed_and_unusual_text_reads_or_fails_as_with_the_grammar(text: str) -> None:
    _same(text)


def test_the_errors_compared_are_errors() -> None:
    for text in MALFORMED:
        with pytest.raises(MlnclaError):
            mln_parser.parse_mln(text, path="m.mln")


def test_what_the_plain_reader_leaves_to_the_grammar() -> None:
    for text in ("S(p)\n1 EXIST y S(y)\n", "S(p)\n1 S(x) =>\n S(x)\n", "S(p)\n1 S(1)\n"):
        assert read_plain_statements(SourceText(text)) is None
    statements = read_plain_statements(SourceText("p = {A}\n// c\nS(p)\n1 S(x)\n"))
    assert statements is not None
    assert [type(s).__name__ for s in statements] == [
        "DomainStatement",
        "PlainFormulaStatement",
        "PlainFormulaStatement",
    ]


# Lines drawn from pieces that are valid, nearly valid and invalid, so that the generated
# models exercise both readers' acceptance boundary.
_predicates = st.sampled_from(["S", "R", "T", "v", "Has-Size", "exist", "S'"])
_arguments = st.sampled_from(
    ["x", "y", "A", "B", "+x", "+A", "x!", "v", "_c", "1", '"s"', "", "f(x)", "Obj-1"]
)
_connectives = st.sampled_from([" ^ ", " v ", " => ", " <=> ", "^", " v", " = ", " ", ","])
_spaces = st.sampled_from(["", " ", "\t", "\r", "\x0c"])


@st.composite
def _atoms(draw: st.DrawFn) -> str:
    args = draw(st.lists(_arguments, min_size=0, max_size=2))
    atom = draw(_predicates) + "(" + ", ".join(args) + ")"
    return (
        draw(st.sampled_from(["", "", "!", "!!", "("]))
        + atom
        + draw(st.sampled_from(["", "", "", ")"]))
    )


@st.composite
def _lines(draw: st.DrawFn) -> str:
    shape = draw(st.sampled_from(["formula", "formula", "formula", "declaration", "type", "any"]))
    if shape == "any":
        return draw(st.text(alphabet="SRx(),!^v=>. 1-/{}", max_size=14))
    if shape == "type":
        return "p = {" + draw(st.sampled_from(["A", "A, B", "", "a", "A,", "1"])) + "}"
    if shape == "declaration":
        return draw(_predicates) + "(" + draw(st.sampled_from(["p", "p, p", "p!", "q", ""])) + ")"
    atoms = draw(st.lists(_atoms(), min_size=1, max_size=4))
    text = atoms[0]
    for atom in atoms[1:]:
        text += draw(_connectives) + atom
    weight = draw(st.sampled_from(["", "1 ", "-0.5 ", "2e3 ", "1.", ".5\t"]))
    end = draw(st.sampled_from(["", "", ".", " // c", " //", ".5"]))
    return draw(_spaces) + weight + text + end


_PRELUDE = "p = {A, B}\nq = {C}\nS(p)\nR(p)\nT(p, q)\n"


@settings(max_examples=120, deadline=None)
@given(st.lists(_lines(), max_size=5), st.sampled_from(["\n", "\r\n"]))
@example(["1 S(x) v R(x) ^ S(A) => R(x)"], "\n")
@example(["1 (S(x) v R(x)) v S(x)"], "\n")
def test_generated_models_read_as_the_grammar_reads_them(lines: list[str], end: str) -> None:
    _same(_PRELUDE + end.join(lines) + end)
