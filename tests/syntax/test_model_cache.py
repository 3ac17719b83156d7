"""Parsed models cached on disk: a hit gives the same model, any change is a miss."""

from __future__ import annotations

from pathlib import Path

import pytest

from mlncla.errors import MlnSyntaxError
from mlncla.syntax import load_mln, mln_builder
from mlncla.syntax.model_cache import model_cache_dir
from mlncla.syntax.printer import format_mln

MODEL = "person = {Anna, Bob}\nSmokes(person)\nCancer(person)\n1.5 Smokes(x) => Cancer(x)\n"


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    folder = model_cache_dir()
    assert folder is not None
    return folder


def _no_parsing(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(*_: object) -> None:
        raise AssertionError("parsed although cached")

    monkeypatch.setattr(mln_builder.ModelBuilder, "run", refuse)


def test_a_second_load_comes_from_the_cache(
    cache: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "model.mln"
    path.write_text(MODEL)
    first = load_mln(path)
    assert len(list(cache.glob("*.pickle"))) == 1
    with monkeypatch.context() as patch:
        _no_parsing(patch)
        again = load_mln(path)
    assert format_mln(again) == format_mln(first)
    assert again.templates[0].span == first.templates[0].span  # positions name this file
    path.write_text(MODEL.replace("1.5", "2.5"))  # changed: parsed again
    assert load_mln(path).weights.tolist() == [2.5]


def test_an_unreadable_entry_is_replaced(cache: Path, tmp_path: Path) -> None:
    path = tmp_path / "model.mln"
    path.write_text(MODEL)
    load_mln(path)
    (entry,) = cache.glob("*.pickle")
    entry.write_bytes(b"not a pickle")
    assert load_mln(path).weights.tolist() == [1.5]
    assert entry.read_bytes() != b"not a pickle"


def test_errors_includes_and_opting_out_are_not_cached(
    cache: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    bad = tmp_path / "bad.mln"
    bad.write_text("Smokes(person\n")
    for _ in range(2):
        with pytest.raises(MlnSyntaxError):
            load_mln(bad)
    (tmp_path / "part.mln").write_text("person = {Anna}\nSmokes(person)\n")
    including = tmp_path / "main.mln"
    including.write_text('#include "part.mln"\n1 Smokes(x)\n')
    load_mln(including)
    monkeypatch.setenv("MLNCLA_MODEL_CACHE", "0")
    plain = tmp_path / "model.mln"
    plain.write_text(MODEL)
    load_mln(plain)
    assert not list(cache.glob("*.pickle"))


def test_a_saved_model_loads_from_the_cache_the_first_time(
    cache: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from mlncla.syntax import parse_mln, save_mln

    model = parse_mln(MODEL.replace("Smokes(x) =>", "Smokes(+x) =>"))
    path = tmp_path / "learned.mln"
    save_mln(model, path)
    assert path.read_text() == format_mln(model, expand=True)
    with monkeypatch.context() as patch:
        _no_parsing(patch)
        loaded = load_mln(path)
    assert format_mln(loaded) == format_mln(parse_mln(path.read_text()))


def test_a_cached_model_keeps_its_plus_variables(cache: Path, tmp_path: Path) -> None:
    path = tmp_path / "model.mln"
    path.write_text(MODEL.replace("Cancer(x)", "Cancer(+x)"))
    first = load_mln(path)
    again = load_mln(path)  # from the cache, with what the entry kept
    assert again._plus == (("x",),)
    assert (
        again.plus_variables
        == first.plus_variables
        == tuple(t.plus_variables for t in first.templates)
    )


def test_the_collector_is_paused_while_a_model_is_unpickled_and_restored(
    cache: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import gc
    import pickle

    from mlncla.syntax import model_cache

    seen = []

    def load(handle: object) -> object:
        seen.append(gc.isenabled())
        return real_load(handle)

    real_load = pickle.load
    path = tmp_path / "model.mln"
    path.write_text(MODEL)
    load_mln(path)
    monkeypatch.setattr(model_cache.pickle, "load", load)
    assert gc.isenabled()
    assert load_mln(path).weights.tolist() == [1.5]
    assert seen == [False] and gc.isenabled()
    gc.disable()  # off before: left off
    try:
        with model_cache.collector_paused():
            assert not gc.isenabled()
        assert not gc.isenabled()
    finally:
        gc.enable()
