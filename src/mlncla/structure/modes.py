"""Mode declarations: which arguments of a predicate relational pathfinding may follow.

One declaration per line (``//`` starts a comment), in the spirit of Aleph's and LoMRF's
modes, one marker per argument::

    mode HasAffordance(+, #)
    mode IsA(+, #)
    mode Parent(-, +)

* ``+`` -- input: an atom of the predicate joins a path only if this argument's constant
  is already on it; in a clause, a variable;
* ``-`` -- output: any constant, which then joins the path (the atom must share at least
  one ``+`` or ``-`` constant with the path); in a clause, a variable;
* ``#`` -- constant: kept as written in the clause (``IsA(o, Tool)``); never links atoms.

A predicate without a declaration gets the default: ``#`` for an argument whose domain is
declared with its constants (a finite set of categories, attributes, ...), ``-`` for the
others (objects, people: the constants the evidence brings).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from mlncla.errors import ArityError, MlnSyntaxError, SourceSpan
from mlncla.model.signature import Signature
from mlncla.model.typing import undeclared_predicate

__all__ = ["MARKERS", "Mode", "default_modes", "parse_modes", "resolve_modes"]

MARKERS = ("+", "-", "#")


@dataclass(frozen=True, slots=True)
class Mode:
    """A predicate's markers, one per argument, and where it was declared."""

    predicate: str
    markers: tuple[str, ...]
    span: SourceSpan | None = None

    def format(self) -> str:
        """The mode as a line of a mode file, ``mode Name(m1, ..., mn)``."""
        return f"mode {self.predicate}({', '.join(self.markers)})"


def _error(message: str, path: str, number: int, column: int, line: str, hint: str) -> Exception:
    span = SourceSpan(path, number, column, None, line)
    return MlnSyntaxError(message, span=span, hint=hint)


_HINT = (
    "write 'mode Name(m1, ..., mn)' with one marker per argument: + (input), - (output), "
    "# (constant)"
)


def _parse_line(line: str, number: int, path: str) -> Mode | None:
    code = line.split("//", 1)[0]
    stripped = code.strip()
    if not stripped:
        return None
    start = len(code) - len(code.lstrip())
    if not stripped.startswith("mode") or stripped[4:5] not in (" ", "\t"):
        raise _error("expected a mode declaration", path, number, start + 1, line, _HINT)
    rest = code[start + 4 :]
    offset = start + 4 + (len(rest) - len(rest.lstrip()))
    body = rest.strip()
    open_at = body.find("(")
    name = body[:open_at].strip() if open_at >= 0 else body
    if not name.isidentifier():
        raise _error(
            f"expected a predicate name, got {name or body!r}",
            path,
            number,
            offset + 1,
            line,
            _HINT,
        )
    if open_at < 0:
        raise _error(
            f"expected '(' after {name!r}", path, number, offset + len(body) + 1, line, _HINT
        )
    if not body.endswith(")"):
        raise _error(
            "expected ')' at the end of the declaration",
            path,
            number,
            offset + len(body) + 1,
            line,
            _HINT,
        )
    markers: list[str] = []
    column = offset + open_at + 2
    for item in body[open_at + 1 : -1].split(","):
        marker = item.strip()
        lead = len(item) - len(item.lstrip())
        if marker not in MARKERS:
            raise _error(
                f"unknown mode marker {marker!r}", path, number, column + lead, line, _HINT
            )
        markers.append(marker)
        column += len(item) + 1
    span = SourceSpan(path, number, offset + 1, offset + len(body) + 1, line)
    return Mode(name, tuple(markers), span)


def parse_modes(text: str, path: str = "<modes>") -> tuple[Mode, ...]:
    """The declarations of a modes file, in order (syntax only; see :func:`resolve_modes`).

    >>> [m.format() for m in parse_modes("mode IsA(+, #)  // by category\\n\\nmode R(-, +)")]
    ['mode IsA(+, #)', 'mode R(-, +)']

    Raises
    ------
    MlnSyntaxError
        A line that is not a declaration, with its file:line:col.
    """
    found = []
    for number, line in enumerate(text.splitlines(), start=1):
        mode = _parse_line(line, number, path)
        if mode is not None:
            found.append(mode)
    return tuple(found)


def default_modes(signature: Signature) -> dict[str, tuple[str, ...]]:
    """``#`` for declared (finite) domains, ``-`` for the others, per predicate."""
    return {
        p.name: tuple("#" if signature.domain(d).declared else "-" for d in p.domains)
        for p in signature.predicates
    }


def resolve_modes(modes: Iterable[Mode], signature: Signature) -> Mapping[str, tuple[str, ...]]:
    """Every predicate's markers: the declared ones, the default for the rest.

    Raises
    ------
    UndeclaredPredicateError
        A mode of a predicate the declarations do not have (with the closest name).
    ArityError
        A mode with another number of markers than the predicate has arguments.
    MlnSyntaxError
        Two modes of one predicate.
    """
    resolved = default_modes(signature)
    seen: dict[str, Mode] = {}
    for mode in modes:
        if not signature.has_predicate(mode.predicate):
            raise undeclared_predicate(mode.predicate, signature, mode.span)
        arity = signature.predicate(mode.predicate).arity
        if len(mode.markers) != arity:
            raise ArityError(
                f"the mode of {mode.predicate} has {len(mode.markers)} markers, the predicate "
                f"has {arity} arguments",
                span=mode.span,
                hint="give one marker (+, - or #) per argument",
            )
        if mode.predicate in seen:
            raise MlnSyntaxError(
                f"a second mode of {mode.predicate} (the first: {seen[mode.predicate].span})",
                span=mode.span,
                hint="keep one mode per predicate",
            )
        seen[mode.predicate] = mode
        resolved[mode.predicate] = mode.markers
    return resolved
