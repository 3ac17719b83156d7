"""Evidence built at run time, from atoms as strings, without a ``.db`` file.

A robot holds its observations in memory: ``["IsA(Cat,Animal)", "!HasSize(Cat,D2)"]``.
Each string is one line of a ``.db`` file (``!`` false, ``?`` unknown, Alchemy's syntax
throughout); an error names the item by its position, as ``<atoms>:2:1`` for the second.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from mlncla.errors import MlnclaError
from mlncla.model.evidence import Database
from mlncla.model.inputs import database_list
from mlncla.options import sequence
from mlncla.syntax.db_parser import parse_database

__all__ = ["database_from_atoms", "database_from_dict", "evidence_databases"]


def database_from_atoms(atoms: Iterable[str], *, source: str = "<atoms>") -> Database:
    """A database of one ground literal per string.

    Raises
    ------
    MlnSyntaxError
        An item that is not a ground literal (its position is the item's number).
    MlnclaError
        An item spanning several lines.

    >>> db = database_from_atoms(["IsA(Cat,Animal)", "!HasSize(Cat,D2)", "?Aff(Cat,Feed)"])
    >>> [(lit.predicate, lit.truth.name) for lit in db.literals]
    [('IsA', 'TRUE'), ('HasSize', 'FALSE'), ('Aff', 'UNKNOWN')]
    >>> database_from_atoms(["IsA(Cat,Animal)", "IsA(Cat"])
    Traceback (most recent call last):
    ...
    mlncla.errors.MlnSyntaxError: <atoms>:2:8: unexpected end of line
        IsA(Cat
               ^
    hint: expected ')', ','
    >>> database_from_atoms("IsA(Cat,Animal)")
    Traceback (most recent call last):
    ...
    mlncla.options.OptionError: atoms must be a sequence of ground literals, got the string 'IsA(Cat,Animal)'
    hint: write atoms=['IsA(Cat,Animal)'] (a string is not split into names)
    """  # noqa: E501
    items = [str(atom) for atom in sequence(atoms, "atoms", of="ground literals")]
    for number, item in enumerate(items, 1):
        if "\n" in item or "\r" in item:
            raise MlnclaError(
                f"{source}: item {number} ({item!r}) spans several lines",
                hint="give one ground literal per item",
            )
    return parse_database("".join(f"{item}\n" for item in items), path=source)


def database_from_dict(values: Mapping[str, bool | None], *, source: str = "<dict>") -> Database:
    """A database from ``{atom: True | False | None}`` (None: unknown).

    Examples
    --------
    >>> db = database_from_dict({"Smokes(Anna)": True, "Smokes(Bob)": False})
    >>> [lit.truth.name for lit in db.literals]
    ['TRUE', 'FALSE']
    """
    prefix = {True: "", False: "!", None: "?"}
    lines = []
    for atom, value in values.items():
        if value not in prefix:
            raise MlnclaError(
                f"{source}: {atom!r} has the value {value!r}",
                hint="use True, False or None (unknown)",
            )
        lines.append(prefix[value] + atom)
    return database_from_atoms(lines, source=source)


def evidence_databases(value: Any, name: str = "evidence") -> list[Database]:
    """The databases a caller means: a :class:`Database`, a sequence of them, or a
    sequence of ground literals as strings (one database, as :func:`database_from_atoms`).

    Raises
    ------
    OptionError
        A bare string, or items that are neither databases nor all strings.
    MlnSyntaxError
        A string that is not a ground literal.

    >>> [len(db) for db in evidence_databases(["IsA(Mug,Container)", "!IsA(Mug,Tool)"])]
    [2]
    """
    if isinstance(value, Database | str | bytes):
        return database_list(value, name)
    items = list(sequence(value, name, of="databases or ground literals"))
    if items and all(isinstance(item, str) for item in items):
        return [database_from_atoms(items, source=f"<{name}>")]
    return database_list(items, name)
