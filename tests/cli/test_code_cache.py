"""Dataclass methods compiled once and kept: the same classes, with or without the file."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from mlncla.cli import code_cache
from mlncla.cli.code_cache import kept_dataclass_code


@pytest.fixture
def folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    return tmp_path / "cache" / "mlncla" / "code"


def _make() -> type:
    @dataclasses.dataclass(frozen=True, slots=True)
    class Span:
        path: str
        line: int = 1
        text: str = dataclasses.field(default="", compare=False)

    return Span


def _check(span: type) -> None:
    first, same, other = span("a.db", 3, "x"), span("a.db", 3, "y"), span("b.db")
    assert first == same and hash(first) == hash(same) and first != other
    assert repr(other).endswith("Span(path='b.db', line=1, text='')")
    with pytest.raises(dataclasses.FrozenInstanceError):
        first.line = 4


def test_a_second_process_runs_the_kept_code_and_makes_the_same_class(
    folder: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    with kept_dataclass_code():
        fresh = _make()
    assert "exec" not in vars(dataclasses)  # the module is as it was
    kept = list(folder.glob("dataclasses-*.marshal"))
    assert len(kept) == 1 and kept[0].stat().st_mode & 0o077 == 0

    def refuse(*_: object, **__: object) -> None:
        raise AssertionError("compiled although kept")

    monkeypatch.setattr(code_cache, "compile", refuse, raising=False)
    with kept_dataclass_code():
        again = _make()
    for span in (fresh, again, _make()):
        _check(span)
    assert again.__init__.__code__.co_filename == "<string>"  # as dataclasses writes it


def test_an_unreadable_file_is_ignored_and_replaced(folder: Path) -> None:
    with kept_dataclass_code():
        _make()
    (kept,) = folder.glob("dataclasses-*.marshal")
    kept.write_bytes(b"not marshal data")
    with kept_dataclass_code():
        _check(_make())
    with kept_dataclass_code():
        _check(_make())
    assert kept.read_bytes() != b"not marshal data"


def test_nothing_is_kept_without_a_usable_cache_directory(
    folder: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(code_cache, "user_cache_dir", lambda _name: None)
    with kept_dataclass_code():
        assert "exec" not in vars(dataclasses)
        _check(_make())
    assert not folder.exists()
