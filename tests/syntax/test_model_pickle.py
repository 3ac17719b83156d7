"""Models pickled for the cache load back equal, also objects not pickled as calls."""

from __future__ import annotations

import io
import pickle
from dataclasses import dataclass, field

from mlncla.datasets import dataset_path
from mlncla.syntax import load_mln, parse_mln
from mlncla.syntax.model_pickle import _positional_fields, dump_model


def _round_trip(value: object) -> object:
    buffer = io.BytesIO()
    dump_model(value, buffer)
    return pickle.loads(buffer.getvalue())


def test_the_affordance_model_loads_back_equal() -> None:
    mln = load_mln(dataset_path("zhu2014") / "affordance.mln")
    again = _round_trip(mln)
    assert again == mln
    assert [t.formula for t in again.templates] == [t.formula for t in mln.templates]  # type: ignore[attr-defined]


def test_a_model_with_hard_formulas_functions_and_open_types_loads_back_equal() -> None:
    mln = parse_mln(
        'p = {A, "b c", 7}\nloc = {K, H}\nloc locOf(p)\nS(p)\nF(p, p)\n'
        "S(x) ^ F(x, y) => S(y).\n-1.5 EXIST y F(x, y)\n2 locOf(x) = K\n"
    )
    assert _round_trip(mln) == mln


@dataclass(frozen=True, slots=True)
class _Plain:
    a: int
    b: tuple[int, ...] = ()


@dataclass(frozen=True, slots=True, kw_only=True)
class _KeywordOnly:
    a: int


@dataclass(frozen=True, slots=True)
class _NotInit:
    a: int
    b: int = field(default=0, init=False)


@dataclass(frozen=True, slots=True)
class _OwnInit:
    a: int

    def __init__(self, a: int) -> None:
        object.__setattr__(self, "a", a * 2)


def test_only_classes_rebuilt_by_their_generated_init_are_pickled_as_calls() -> None:
    assert _positional_fields(_Plain) == ("a", "b")
    assert _positional_fields(_KeywordOnly) is None
    assert _positional_fields(_NotInit) is None
    assert _positional_fields(_OwnInit) is None
    assert _positional_fields(dict) is None
    values = [_Plain(1, (2,)), _KeywordOnly(a=3), _NotInit(4), _OwnInit(5)]
    assert _round_trip(values) == values
