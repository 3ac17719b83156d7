"""One registry mechanism for every plug-in (inference algorithms, learners, strategies).

>>> algorithms: Registry[str] = Registry("inference algorithm")
>>> algorithms.register("exact", "enumerate")
>>> algorithms.get("exact")
'enumerate'
>>> try:
...     algorithms.get("exakt")
... except UnknownNameError as error:
...     print(error)
unknown inference algorithm 'exakt'; did you mean 'exact'? (valid: exact)
"""

from __future__ import annotations

import difflib
from collections.abc import Iterator
from typing import Generic, TypeVar

from mlncla.errors import MlnclaError

__all__ = ["Registry", "UnknownNameError"]

T = TypeVar("T")


class UnknownNameError(MlnclaError, KeyError):
    """A plug-in name that is not registered."""


class Registry(Generic[T]):
    """Named plug-ins of one kind; unknown names list the valid ones and the closest."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._items: dict[str, T] = {}

    def register(self, name: str, item: T, *, replace: bool = False) -> None:
        """Register ``item`` under ``name``.

        Raises
        ------
        ValueError
            If ``name`` is already registered and ``replace`` is False.
        """
        if name in self._items and not replace:
            raise ValueError(f"{self.kind} {name!r} is already registered")
        self._items[name] = item

    def get(self, name: str) -> T:
        """The item registered under ``name``.

        Raises
        ------
        UnknownNameError
            If ``name`` is not registered; the message lists the valid names and the closest one.
        """
        try:
            return self._items[name]
        except KeyError:
            pass
        guess = difflib.get_close_matches(name, list(self._items), n=1)
        hint = f"; did you mean {guess[0]!r}?" if guess else ""
        raise UnknownNameError(
            f"unknown {self.kind} {name!r}{hint} (valid: {', '.join(sorted(self._items))})"
        ) from None

    def names(self) -> tuple[str, ...]:
        """The registered names, sorted."""
        return tuple(sorted(self._items))

    def __contains__(self, name: object) -> bool:
        return name in self._items

    def __iter__(self) -> Iterator[str]:
        return iter(sorted(self._items))
