"""Pickling models for the model cache so that they load quickly.

A frozen dataclass with slots pickles its fields as a state that unpickling sets one by
one through ``dataclasses.fields`` (Python's generated ``__setstate__``): a learned model
of 1,414 formulas is 22,000 such objects, 59 ms to load. Pickled as a call of the class
on its fields instead, the same model loads in 26 ms. Only classes whose ``__init__`` is
the one dataclasses generated, with every field a positional init argument, are pickled
that way; any other object is pickled as usual.
"""

from __future__ import annotations

import dataclasses
import pickle
from collections.abc import Callable
from operator import attrgetter
from typing import IO, Any

__all__ = ["dump_model"]

_FIELDS: dict[type, tuple[str, ...] | None] = {}


def _positional_fields(cls: type) -> tuple[str, ...] | None:
    """The fields ``cls(*values)`` takes, or None if it cannot be rebuilt that way."""
    if cls in _FIELDS:
        return _FIELDS[cls]
    names: tuple[str, ...] | None = None
    params = getattr(cls, "__dataclass_params__", None)
    code = getattr(cls.__dict__.get("__init__"), "__code__", None)
    if (
        params is not None
        and params.frozen
        and "__slots__" in cls.__dict__
        and code is not None
        and code.co_filename == "<string>"  # written by dataclasses, not by hand
    ):
        fields = dataclasses.fields(cls)
        if all(f.init and not f.kw_only for f in fields):
            names = tuple(f.name for f in fields)
    _FIELDS[cls] = names
    return names


class _Reducers(dict[type, Callable[[Any], tuple[type, tuple[Any, ...]]]]):
    """The pickler's dispatch table: for each class that can be rebuilt by a call, the
    reduction ``(cls, fields)``, made on first use with a C ``attrgetter`` (a Python
    ``reducer_override`` would be called for every object, 40 ms for a learned model).
    Any other class is a KeyError, which makes the pickler reduce it as usual."""

    def __missing__(self, cls: type) -> Callable[[Any], tuple[type, tuple[Any, ...]]]:
        names = _positional_fields(cls)
        if names is None:
            raise KeyError(cls)
        if len(names) == 1:
            one = attrgetter(names[0])
            reducer = lambda obj: (cls, (one(obj),))  # noqa: E731
        else:
            every = attrgetter(*names)
            reducer = lambda obj: (cls, every(obj))  # noqa: E731
        self[cls] = reducer
        return reducer


def dump_model(value: object, handle: IO[bytes]) -> None:
    """Pickle ``value`` into ``handle`` (read back with :func:`pickle.load`).

    >>> import io, pickle
    >>> from mlncla.errors import SourceSpan
    >>> buffer = io.BytesIO()
    >>> dump_model([SourceSpan("a.db", 3, 1, 6, "Smoke(Anna)")], buffer)
    >>> pickle.loads(buffer.getvalue())[0].line_text
    'Smoke(Anna)'
    """
    pickler = pickle.Pickler(handle, protocol=pickle.HIGHEST_PROTOCOL)
    pickler.dispatch_table = _Reducers()
    pickler.dump(value)
