"""File-level reading: #include names the OS cannot take are positioned errors; a UTF-8
byte-order mark is accepted (as Alchemy does) without shifting positions."""

from __future__ import annotations

from pathlib import Path

import pytest

from mlncla.errors import IncludeError, MlnSyntaxError
from mlncla.model import Evidence
from mlncla.syntax import load_database, load_mln, parse_mln

BOM = "\ufeff"


@pytest.mark.parametrize(
    ("name", "what"),
    [
        ("a\x00b.mln", "contains a NUL character"),
        ("x" * 300 + ".mln", "has a component of 304 bytes"),
        ("folder/" + "y" * 256 + "/z.mln", "has a component of 256 bytes"),
    ],
)
def test_include_of_a_name_the_file_system_cannot_take(name: str, what: str) -> None:
    text = f'p = {{A}}\n#include "{name}"\nS(p)\n'
    with pytest.raises(IncludeError) as info:
        parse_mln(text, path="m.mln")
    error = info.value
    assert error.span is not None
    assert (error.span.path, error.span.line, error.span.column) == ("m.mln", 2, 1)
    assert what in str(error)
    assert "hint:" in str(error)


def test_include_of_a_name_with_a_nul_from_a_file(tmp_path: Path) -> None:
    model = tmp_path / "m.mln"
    model.write_text('p = {A}\nS(p)\n#include "b\x00.mln"\n')
    with pytest.raises(IncludeError) as info:
        load_mln(model)
    assert str(info.value).startswith(f"{model}:3:1: #include ")


def test_an_mln_with_a_byte_order_mark_is_read(tmp_path: Path) -> None:
    model = tmp_path / "bom.mln"
    model.write_bytes((BOM + "p = {A, B}\nS(p)\n1.5 S(x)\n").encode("utf-8"))
    mln = load_mln(model)
    assert [d.name for d in mln.signature.domains] == ["p"]
    assert mln.weights.tolist() == [1.5]


def test_positions_after_a_byte_order_mark_stay_right(tmp_path: Path) -> None:
    model = tmp_path / "bad.mln"
    model.write_bytes((BOM + "p = {A} &\n").encode("utf-8"))
    with pytest.raises(MlnSyntaxError) as info:
        load_mln(model)
    span = info.value.span
    assert span is not None
    assert (span.line, span.column) == (1, 9)
    assert span.line_text == "p = {A} &"


def test_a_database_with_a_byte_order_mark_is_read(tmp_path: Path) -> None:
    model = tmp_path / "m.mln"
    model.write_text("p = {A, B}\nS(p)\n1 S(x)\n")
    db = tmp_path / "bom.db"
    db.write_bytes((BOM + "S(A)\n!S(B)\n").encode("utf-8"))
    database = load_database(db)
    assert [lit.args for lit in database.literals] == [("A",), ("B",)]
    assert database.literals[0].span is not None
    assert database.literals[0].span.column == 1
    evidence = Evidence.from_databases(load_mln(model).signature, [database])
    assert evidence.values.tolist() == [1, 0]


def test_an_included_file_with_a_byte_order_mark_is_read(tmp_path: Path) -> None:
    (tmp_path / "decl.mln").write_bytes((BOM + "p = {A}\nS(p)\n").encode("utf-8"))
    model = tmp_path / "m.mln"
    model.write_text('#include "decl.mln"\n2 S(x)\n')
    assert load_mln(model).weights.tolist() == [2.0]
