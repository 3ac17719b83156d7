"""Inference output files: Alchemy's ``.result`` and mlncla's ``.result`` / JSON.

Alchemy's ``infer`` writes one query atom per line::

    Smokes(Bob) 0.846615        marginals (-ms, -p, -bp; smoothed into [4.9995e-05, 0.99995])
    Smokes(Bob) 1               MAP state of every query atom (-a)
    Smokes(Bob)                 MAP, only the true atoms (-m)
    Smokes(Bob) 0.846615 1      marginal and evidence value (-queryEvidence, lazy)

``mlncla infer`` writes the first two forms, or JSON (``--format json``) with a
``marginals`` or ``map_state`` object. Blank lines and ``//`` comments are skipped.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from mlncla.errors import ContradictoryEvidenceError, MlnSyntaxError, SourceSpan
from mlncla.model.evidence import Database, Truth
from mlncla.syntax.query import parse_atom_text
from mlncla.syntax.source import read_source

__all__ = [
    "RESULT_KINDS",
    "LabelledResult",
    "ResultFile",
    "label_result",
    "load_result",
    "parse_result",
]

RESULT_KINDS = ("marginals", "map", "positive")


@dataclass(frozen=True, eq=False)
class ResultFile:
    """The atoms of an inference output and their probabilities (0/1 for MAP).

    ``kind`` is ``marginals``, ``map`` (0/1 for every atom) or ``positive`` (Alchemy's
    ``-m``: only the atoms true in the MAP state are listed).
    """

    atoms: tuple[tuple[str, tuple[str, ...]], ...]
    probabilities: NDArray[np.float64]
    kind: str = "marginals"
    source: str | None = field(default=None, compare=False)

    def __len__(self) -> int:
        return len(self.atoms)

    def names(self) -> list[str]:
        """The atoms written as ``Smokes(Bob)``, in file order."""
        return [f"{p}({','.join(args)})" for p, args in self.atoms]

    def predicates(self) -> tuple[str, ...]:
        """The predicates of the atoms, in order of first appearance."""
        return tuple(dict.fromkeys(p for p, _ in self.atoms))

    def marginals(self) -> dict[str, float]:
        """``{"Smokes(Bob)": 0.85, ...}`` in file order."""
        return dict(zip(self.names(), self.probabilities.tolist(), strict=True))


@dataclass(frozen=True, eq=False)
class LabelledResult:
    """A result's atoms with their true values, ready to score (one entry per atom)."""

    predicates: tuple[str, ...]
    truth: NDArray[np.bool_]
    probabilities: NDArray[np.float64]
    unknown: int = 0
    not_in_truth: tuple[str, ...] = ()


def label_result(result: ResultFile, truth: Database) -> LabelledResult:
    """Pair each atom of ``result`` with its value in ``truth``, as Alchemy's evaluation
    does: atoms are true or false as the truth database writes them, and atoms it does not
    list are false (closed world). Atoms it marks unknown (``?P(A)``) are left out.

    A positive-only MAP listing (``kind == "positive"``) also scores, as predicted false,
    the atoms of its predicates that the truth database lists but the result does not.
    ``not_in_truth`` names result predicates without any atom in ``truth`` (all false:
    usually the wrong truth file).

    >>> from mlncla.syntax import parse_database
    >>> result = parse_result("P(A) 0.9\\nP(B) 0.2\\n")
    >>> labelled = label_result(result, parse_database("P(A)"))
    >>> labelled.truth.tolist(), labelled.probabilities.tolist()
    ([True, False], [0.9, 0.2])

    Raises
    ------
    ContradictoryEvidenceError
        The truth database gives an atom two values.
    """
    values: dict[tuple[str, tuple[str, ...]], Truth] = {}
    for lit in truth.literals:
        atom = (lit.predicate, lit.args)
        earlier = values.setdefault(atom, lit.truth)
        if earlier != lit.truth:
            raise ContradictoryEvidenceError(
                f"truth database gives {lit.predicate}({','.join(lit.args)}) two values",
                span=lit.span,
                hint="list each atom once",
            )
    atoms = list(result.atoms)
    probabilities = result.probabilities.tolist()
    if result.kind == "positive":
        listed, wanted = set(atoms), set(result.predicates())
        extra = [a for a in values if a[0] in wanted and a not in listed]
        atoms += extra
        probabilities += [0.0] * len(extra)
    keep = [values.get(a, Truth.FALSE) != Truth.UNKNOWN for a in atoms]
    in_truth = {p for p, _ in values}
    return LabelledResult(
        predicates=tuple(a[0] for a, k in zip(atoms, keep, strict=True) if k),
        truth=np.array(
            [values.get(a) == Truth.TRUE for a, k in zip(atoms, keep, strict=True) if k],
            dtype=bool,
        ),
        probabilities=np.array(
            [p for p, k in zip(probabilities, keep, strict=True) if k], dtype=np.float64
        ),
        unknown=keep.count(False),
        not_in_truth=tuple(p for p in result.predicates() if p not in in_truth),
    )


def parse_result(text: str, *, path: str = "<string>") -> ResultFile:
    """Parse the text of a ``.result`` (or mlncla JSON) file.

    >>> r = parse_result("Smokes(Bob) 0.8\\nSmokes(Anna) 0.25\\n")
    >>> r.kind, r.marginals()
    ('marginals', {'Smokes(Bob)': 0.8, 'Smokes(Anna)': 0.25})
    >>> parse_result("Smokes(Bob)\\n").kind
    'positive'

    Raises
    ------
    MlnSyntaxError
        A line is not an atom with a probability, a probability is outside [0, 1], lines
        mix the forms, or an atom is listed twice.
    """
    if text.lstrip().startswith("{"):
        return _parse_json(text, path)
    atoms: list[tuple[str, tuple[str, ...]]] = []
    values: list[float] = []
    bare: bool | None = None
    seen: dict[tuple[str, tuple[str, ...]], int] = {}
    for number, line in enumerate(text.splitlines(), start=1):
        content = line.split("//", 1)[0].strip()
        if not content:
            continue
        span = SourceSpan(path, number, line.index(content[0]) + 1, None, line)
        atom, columns = _atom(content, span)
        if len(columns) > 2:
            raise MlnSyntaxError(
                f"expected an atom and a probability, found {len(columns)} values",
                span=span,
                hint="write 'Pred(A,B) 0.87' (or the atom alone for a MAP listing)",
            )
        if bare is None:
            bare = not columns
        elif bare != (not columns):
            raise MlnSyntaxError(
                "this line has a probability; earlier lines list atoms only"
                if bare
                else "this line has no probability; earlier lines have one",
                span=span,
                hint="a result file lists atoms with probabilities, or only the true atoms",
            )
        value = 1.0 if not columns else _probability(columns[0], span)
        if atom in seen:
            raise MlnSyntaxError(
                f"atom '{content.split()[0]}' is listed twice (first on line {seen[atom]})",
                span=span,
            )
        seen[atom] = number
        atoms.append(atom)
        values.append(value)
    kind = "positive" if bare else _kind(values)
    return ResultFile(tuple(atoms), _frozen(values), kind, path)


def load_result(path: str | Path) -> ResultFile:
    """Read an inference output file (Alchemy's or mlncla's ``.result``, or mlncla JSON).

    Raises
    ------
    InputFileError
        The file cannot be read.
    MlnSyntaxError
        As :func:`parse_result`, with the file and line.
    """
    source = read_source(path)
    return parse_result(source.text, path=source.path)


def _atom(content: str, span: SourceSpan) -> tuple[tuple[str, tuple[str, ...]], list[str]]:
    try:
        name, args, rest = parse_atom_text(content)
    except ValueError as error:
        raise MlnSyntaxError(
            str(error), span=span, hint="write one ground atom per line: 'Pred(A,B) 0.87'"
        ) from None
    if args is None:
        args = ()
    variables = [term for term, is_variable in args if is_variable]
    if variables:
        raise MlnSyntaxError(
            f"'{variables[0]}' starts with a lower-case letter, so it reads as a variable; "
            "a result lists ground atoms",
            span=span,
            hint="quote it or capitalise it",
        )
    return (name, tuple(term for term, _ in args)), rest.split()


def _probability(text: str, span: SourceSpan) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not 0.0 <= value <= 1.0:
        raise MlnSyntaxError(
            f"'{text}' is not a probability",
            span=span,
            hint="a probability is a number between 0 and 1",
        )
    return value


def _kind(values: list[float]) -> str:
    return "map" if values and all(v in (0.0, 1.0) for v in values) else "marginals"


def _frozen(values: list[float]) -> NDArray[np.float64]:
    array = np.array(values, dtype=np.float64)
    array.setflags(write=False)
    return array


def _parse_json(text: str, path: str) -> ResultFile:
    span = SourceSpan(path, 1, 1)
    try:
        payload = json.loads(text)
    except json.JSONDecodeError as error:
        bad = SourceSpan(path, error.lineno, error.colno)
        raise MlnSyntaxError(f"invalid JSON: {error.msg}", span=bad) from None
    table = None
    if isinstance(payload, dict):
        table = payload.get("marginals", payload.get("map_state"))
    if not isinstance(table, dict):
        raise MlnSyntaxError(
            "JSON result has no 'marginals' or 'map_state' object",
            span=span,
            hint="pass the output of 'mlncla infer --format json'",
        )
    atoms, values = [], []
    for name, value in table.items():
        atom, rest = _atom(str(name), span)
        if rest or isinstance(value, bool) or not isinstance(value, int | float):
            raise MlnSyntaxError(f"entry {name!r}: {value!r} is not a probability", span=span)
        atoms.append(atom)
        values.append(_probability(str(value), span))
    kind = "map" if "map_state" in payload and "marginals" not in payload else "marginals"
    return ResultFile(tuple(atoms), _frozen(values), kind, path)
