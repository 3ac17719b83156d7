"""The plain-line reader gives the grammar's databases, spans and errors, byte for byte.

``parse_database`` reads plain atom lines itself (:mod:`mlncla.syntax.fast_db`) and the
rest with the grammar; ``parse_with_grammar`` is the grammar alone, the oracle here.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from mlncla.errors import MlnclaError
from mlncla.model.evidence import Database
from mlncla.syntax import database_from_atoms, parse_database
from mlncla.syntax.db_grammar import parse_with_grammar
from mlncla.syntax.fast_db import read_plain_lines
from mlncla.syntax.source import SourceText
from tests.conftest import GOLDEN, SHARED

ROOT = Path(__file__).parents[2]
DB_FILES = sorted(
    {
        *(ROOT / "src" / "mlncla" / "datasets").rglob("*.db"),
        *GOLDEN.rglob("*.db"),
        *(Path(__file__).parent / "fuzz_corpus").glob("*.db"),
        *((SHARED / "conformance").rglob("*.db") if SHARED.is_dir() else ()),
    }
)


def _outcome(read: object, text: str, path: str) -> object:
    """The literals with their spans, or the error's class and full text."""
    try:
        database = read(text, path=path) if read is parse_database else read(SourceText(text, path))  # type: ignore[operator]
    except MlnclaError as error:
        return type(error), str(error), error.span
    assert isinstance(database, Database)
    return database.source, [(lit, lit.span) for lit in database.literals]


def _same(text: str, path: str = "e.db") -> None:
    assert _outcome(parse_database, text, path) == _outcome(parse_with_grammar, text, path)


def test_the_repository_has_evidence_files_to_compare() -> None:
    assert len(DB_FILES) >= 20


@pytest.mark.parametrize("path", DB_FILES, ids=[str(p.relative_to(p.parents[1])) for p in DB_FILES])
def test_every_evidence_file_reads_as_the_grammar_reads_it(path: Path) -> None:
    _same(path.read_text(encoding="utf-8"), str(path))


MALFORMED = [
    "Smokes(Anna)\n0.7 Smokes(Bob)\n",  # soft evidence
    "Smokes(motherOf(Anna))\n",  # function term inside an atom
    "Age(Anna) = 3\n",
    "Smokes(anna)\n",  # a variable's name
    "Smokes(Anna)\nSmokes(_x, b)\n",
    "P(A)\nP(B)\nP(C",
    "P(A))\n",
    "P(A,)\n",
    "P(,A)\n",
    "P(A B)\n",
    "P(A) Q(B)\n",
    "!!P(A)\n",
    "!?P(A)\n",
    "! \n",
    "!// c\nP(A)\n",
    "P(A) / c\n",
    "P(1.5)\n",
    "P(1e3)\n",
    "P(12A)\n",
    "P(A-)\n",
    "P(A -1)\n",
    'P("open)\n',
    "P(A)\n/* unterminated\nQ(B)\n",
    "P(A)\x0bQ(B)\n",
    "P(A)\rQ(B)\n",
    "P(A)\n\nQ(B)\n$\n",
    "Kitchen = locOf(r2)\n",
    "Kitchen(A) = locOf(R2)\n",
    "A = B\n",
    "Kitchen = locOf(motherOf(R2))\n",
    "P(A)\nK = f(A)\nQ(b)\n",
    "P(A)\nK = f(a)\nQ(B)\n",
    "P(A, t+1)\n",
    "P(A, t++)\n",
    "P(A)\n\u2028Q(B)\n",
]
UNUSUAL = [
    "",
    "\n\n",
    "// only a comment",
    "  P  (  A  ,  B  )   // spaced\n",
    "\tP(A)\r\n!Q(B, C)\r\n",
    "\ufeffP(A)\n",
    'P("a, b", "", "x // y", -007, 0, -0)\n',
    "P()\nQ\n?R(A)\n! S(A)\n",
    "Has-Size(Obj-1, Big')\n_P(_a)\n",
    "P(A)\n/* a block\n comment */\nQ(B)\n",
    "Kitchen = locOf(R2)\n!Hall = locOf(R1)\n?Kitchen = locOf(R1)\nP(A)\n",
    '"Home" = locOf(R2)\n3 = age(Anna)\nP(A)\n',
    "P(A)\x0cQ\n",
    "P(A)\x0c\n\x0c\nQ(B)\n",
    "P(A)\n\x85Q(B)\n",
]


@pytest.mark.parametrize("text", MALFORMED + UNUSUAL)
def test_malformed_and_unusual_text_reads_or_fails_as_with_the_grammar(text: str) -> None:
    _same(text)


def test_the_errors_compared_are_errors() -> None:
    for text in MALFORMED:
        with pytest.raises(MlnclaError):
            parse_with_grammar(SourceText(text, "e.db"))


def test_plain_lines_are_read_without_the_grammar() -> None:
    items = read_plain_lines(SourceText("P(A)\n\n// c\n!Q(B, 7)\nK = f(A)\n?R\n"))
    assert items is not None
    assert [item if isinstance(item, int) else item.predicate for item in items] == [
        "P",
        "Q",
        5,
        "R",
    ]
    assert read_plain_lines(SourceText("P(A)\n/* c */\n")) is None


def test_database_from_atoms_takes_the_same_path() -> None:
    atoms = ["IsA(Cat, Animal)", "!HasSize(Cat, D2)", "Kitchen = locOf(R2)"]
    assert (
        database_from_atoms(atoms).literals
        == parse_with_grammar(SourceText("".join(f"{a}\n" for a in atoms), "<atoms>")).literals
    )
    with pytest.raises(MlnclaError) as error:
        database_from_atoms(["IsA(Cat,Animal)", "IsA(Cat"])
    assert str(error.value).startswith("<atoms>:2:8: unexpected end of line")


def test_plain_evidence_does_not_load_the_grammar() -> None:
    code = (
        "import sys\n"
        "from mlncla.syntax.db_parser import parse_database\n"
        "parse_database('P(A)\\n!Q(B, \"c\")\\n')\n"
        "print('lark' in sys.modules)\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout.strip() == "False"


# Lines drawn from pieces that are valid, nearly valid and invalid, so that the generated
# files exercise both readers' acceptance boundary.
_names = st.sampled_from(["P", "Smokes", "Has-Size", "a", "_p", "P'", "p-1", "Q2"])
_arguments = st.sampled_from(
    ["A", "Obj-1", "B'", "anna", "_x", '"x, y"', '""', "007", "-0", "-12", "1.5", "1e3", "A-",
     "f(A)", "", " "]
)  # fmt: skip
_spaces = st.sampled_from(["", " ", "\t", "  ", "\r", "\x0c"])
_endings = st.sampled_from(["", " // note", "// x", " /", " 0.7", " Q(A)", ")"])


@st.composite
def _lines(draw: st.DrawFn) -> str:
    shape = draw(st.sampled_from(["atom", "atom", "atom", "blank", "function", "soft", "any"]))
    if shape == "blank":
        return draw(st.sampled_from(["", "// comment", "  ", "/* block */", "/* open"]))
    if shape == "any":
        return draw(st.text(alphabet='PA(),!? -"/=.1a\t', max_size=12))
    space = draw(_spaces)
    args = draw(st.lists(_arguments, max_size=3))
    atom = draw(_names) + space
    if args or draw(st.booleans()):
        atom += "(" + f"{space},{space}".join(args) + ")"
    if shape == "function":
        value = draw(st.sampled_from(["Kitchen", "3", '"H"', "k"]))
        return f"{value} = {atom}"
    if shape == "soft":
        return f"0.5 {atom}"
    mark = draw(st.sampled_from(["", "", "!", "?", "! "]))
    return space + mark + atom + draw(_endings)


@settings(max_examples=400, deadline=None)
@given(st.lists(_lines(), max_size=6), st.sampled_from(["\n", "\r\n"]))
@example(["P(A)", "K = f(A)", "Q(B)"], "\n")
@example(["P(a)", "K = f(A)"], "\n")
def test_generated_databases_read_as_the_grammar_reads_them(lines: list[str], end: str) -> None:
    _same(end.join(lines) + end)
