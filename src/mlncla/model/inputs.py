"""What callers hand the API, made uniform: atom spellings and sequences of databases.

An atom is looked up by its text in many places (``result.probability``, ``explain``, a
query's ``explain`` list, the service): ``"HasAffordance(Mug, Grasp)"``,
``"HasAffordance(Mug,Grasp)"`` and ``" HasAffordance( Mug ,Grasp ) "`` are one atom, so
every lookup goes through :func:`canonical_atom` first. The canonical spelling is the
one results print (:meth:`~mlncla.model.evidence.AtomIndex.format_atoms`): no spaces
outside quotes, and a quoted constant without its quotes (as the parsers store it).
"""

from __future__ import annotations

from typing import Any

from mlncla.model.evidence import Database
from mlncla.options import OptionError, sequence

__all__ = ["canonical_atom", "database_list"]


def _arguments(text: str) -> list[str]:
    """``text`` split at the commas outside double quotes."""
    parts: list[str] = []
    current: list[str] = []
    quoted = False
    for char in text:
        if char == '"':
            quoted = not quoted
        if char == "," and not quoted:
            parts.append("".join(current))
            current = []
        else:
            current.append(char)
    parts.append("".join(current))
    return parts


def _constant(text: str) -> str:
    text = text.strip()
    if len(text) >= 2 and text[0] == text[-1] == '"':
        return text[1:-1]
    return text


def canonical_atom(text: str) -> str:
    """The one spelling of a ground atom that results and explanations use.

    Text that is not of the shape ``Name(args)`` is returned stripped, so a lookup of
    it fails with the caller's own message (naming the closest atoms).

    Examples
    --------
    >>> canonical_atom("HasAffordance(Mug, Grasp)")
    'HasAffordance(Mug,Grasp)'
    >>> canonical_atom("  HasAffordance ( Mug ,Grasp  ) ")
    'HasAffordance(Mug,Grasp)'
    >>> canonical_atom('Says(Ann, "Hello, World")')
    'Says(Ann,Hello, World)'
    >>> canonical_atom("Heads()")
    'Heads()'
    """
    text = text.strip()
    opening = text.find("(")
    if opening <= 0 or not text.endswith(")"):
        return text
    name = text[:opening].strip()
    inner = text[opening + 1 : -1]
    if not inner.strip():
        return f"{name}()"
    return f"{name}({','.join(_constant(a) for a in _arguments(inner))})"


_HINT = "parse .db text with parse_database(text), atoms with database_from_atoms([...])"


def database_list(value: Any, name: str = "databases") -> list[Database]:
    """``value`` as a list of databases: one :class:`Database` is a list of one.

    Raises
    ------
    OptionError
        A bare string, or an item that is not a :class:`Database`.

    Examples
    --------
    >>> database_list(Database())
    [Database(0 literals of 0 predicates)]
    >>> database_list("Smokes(Anna)", "evidence")
    Traceback (most recent call last):
    ...
    mlncla.options.OptionError: evidence must be a sequence of databases, got the string 'Smokes(Anna)'
    hint: parse .db text with parse_database(text), atoms with database_from_atoms([...])
    """  # noqa: E501
    if isinstance(value, Database):
        return [value]
    items = list(sequence(value, name, of="databases", hint=_HINT))
    for position, item in enumerate(items):
        if not isinstance(item, Database):
            raise OptionError(
                f"{name} must be a Database or a sequence of them; item {position} is "
                f"{type(item).__name__} {item!r}"[:300],
                hint=_HINT,
            )
    return items
