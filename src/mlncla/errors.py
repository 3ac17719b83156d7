"""The error hierarchy: one root, :class:`MlnclaError`, and a source position type.

Every user-facing error says what is wrong, where (``file:line:col``, with the line and a
caret) and how to fix it. Each subclass also inherits the built-in exception a caller would
naturally catch (``ValueError``, ``KeyError``, ``OSError``), so ``except ValueError`` keeps
working for code that does not know about mlncla.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import ParamSpec, TypeVar

__all__ = [
    "ArityError",
    "BlockConstraintError",
    "ContradictoryEvidenceError",
    "ConvergenceError",
    "DeclarationError",
    "DomainError",
    "EvidenceError",
    "GroundingError",
    "GroundingLimitError",
    "HardConstraintError",
    "IncludeError",
    "InferenceError",
    "InputFileError",
    "MlnSyntaxError",
    "MlnclaError",
    "NotQueriedError",
    "OutOfMemoryError",
    "OutputFileError",
    "SemanticError",
    "SourceSpan",
    "TemplateError",
    "TypeConflictError",
    "UndeclaredPredicateError",
    "UnsupportedSyntaxError",
    "guard_memory",
]


@dataclass(frozen=True, slots=True)
class SourceSpan:
    """A position in a source file: 1-based line and column, and the text of that line.

    Examples
    --------
    >>> span = SourceSpan("smokers.db", 3, 1, 6, "Smoke(Anna)")
    >>> str(span)
    'smokers.db:3:1'
    >>> print(span.excerpt())
        Smoke(Anna)
        ^~~~~
    """

    path: str
    line: int
    column: int
    end_column: int | None = None
    line_text: str = ""

    def __str__(self) -> str:
        return f"{self.path}:{self.line}:{self.column}"

    def excerpt(self) -> str:
        """The source line and a caret (with tildes over the rest of the span) below it."""
        if not self.line_text:
            return ""
        text = self.line_text.rstrip("\n").expandtabs(1)
        width = 1
        if self.end_column is not None and self.end_column > self.column:
            width = self.end_column - self.column
        marker = " " * (self.column - 1) + "^" + "~" * (width - 1)
        return f"    {text}\n    {marker}"


class MlnclaError(Exception):
    """Root of every error mlncla raises on bad input.

    Parameters
    ----------
    message
        What is wrong, with the offending value.
    span
        Where it is, if it comes from a file.
    hint
        How to fix it, or the valid options.
    """

    def __init__(self, message: str, *, span: SourceSpan | None = None, hint: str | None = None):
        super().__init__(message)
        self.message = message
        self.span = span
        self.hint = hint

    def __str__(self) -> str:
        head = f"{self.span}: {self.message}" if self.span is not None else self.message
        parts = [head]
        if self.span is not None and self.span.line_text:
            parts.append(self.span.excerpt())
        if self.hint:
            parts.append(f"hint: {self.hint}")
        return "\n".join(parts)

    def __reduce__(self) -> tuple[object, ...]:
        # Keyword-only arguments do not survive the default pickling; worker processes
        # (joblib, dask) must be able to send these errors back.
        return (_rebuild_error, (type(self), self.message, self.span, self.hint))


def _rebuild_error(
    cls: type[MlnclaError], message: str, span: SourceSpan | None, hint: str | None
) -> MlnclaError:
    return cls(message, span=span, hint=hint)


class InputFileError(MlnclaError, OSError):
    """A file cannot be read (missing, not a file, not UTF-8)."""


class OutputFileError(MlnclaError, OSError):
    """A result cannot be written where asked (missing directory, a directory, read-only)."""


class IncludeError(InputFileError):
    """An ``#include`` names a missing file or forms a cycle."""


class MlnSyntaxError(MlnclaError, ValueError):
    """The text is not valid Alchemy syntax."""


class UnsupportedSyntaxError(MlnSyntaxError):
    """Valid in some MLN dialect, but not supported by mlncla (yet)."""


class SemanticError(MlnclaError, ValueError):
    """Well-formed text that is inconsistent with the declarations."""


class UndeclaredPredicateError(SemanticError, KeyError):
    """A predicate is used but never declared."""


class DeclarationError(SemanticError):
    """A type or predicate is declared twice in incompatible ways, or declared wrongly."""


class ArityError(SemanticError):
    """A predicate is used with the wrong number of arguments."""


class DomainError(SemanticError, KeyError):
    """A constant is outside the declared (finite) domain of its argument."""


class TypeConflictError(SemanticError):
    """A variable is used in argument positions of different domains."""


class TemplateError(SemanticError):
    """A ``+`` (per-constant weight) marker is misplaced."""


class EvidenceError(SemanticError):
    """An evidence database is inconsistent."""


class ContradictoryEvidenceError(EvidenceError):
    """The same ground atom is given two different truth values."""


class BlockConstraintError(EvidenceError):
    """A ``!`` (exactly-one) block has more than one true atom."""


class GroundingError(MlnclaError, ValueError):
    """The model cannot be grounded against this evidence."""


class GroundingLimitError(GroundingError):
    """Grounding would exceed the configured size limit."""


class FormulaSizeError(GroundingLimitError):
    """A formula's quantifier expansion or conjunctive normal form is beyond its limit."""


class HardConstraintError(GroundingError):
    """The evidence (or the hard formulas together) violates a hard formula."""


class InferenceError(MlnclaError, ValueError):
    """Inference was asked something it cannot answer (unknown atom, bad option)."""


class NotQueriedError(InferenceError, KeyError):
    """An atom that is not a query atom of a result (``result.probability``, ``explain``)."""


class ConvergenceError(MlnclaError, RuntimeError):
    """Asked to be strict, sampling did not converge (its chains disagree, or SampleSAT
    could not keep the constraints): the marginals cannot be trusted."""


class OutOfMemoryError(MlnclaError, MemoryError):
    """The computation needed more memory than the machine could give."""


_P = ParamSpec("_P")
_R = TypeVar("_R")


def guard_memory(what: str, hint: str) -> Callable[[Callable[_P, _R]], Callable[_P, _R]]:
    """Turn a :class:`MemoryError` raised inside the decorated entry point into an
    :class:`OutOfMemoryError` saying what ran out and how to ask for less.

    The size limits refuse what they can estimate before allocating; this catches the
    rest (an estimate that fell short, a machine already short of memory).

    Examples
    --------
    >>> @guard_memory("the example", "ask for less")
    ... def greedy() -> None:
    ...     raise MemoryError("Unable to allocate 8.0 GiB")
    >>> greedy()
    Traceback (most recent call last):
    ...
    mlncla.errors.OutOfMemoryError: out of memory during the example (Unable to allocate 8.0 GiB)
    hint: ask for less
    """

    def decorate(function: Callable[_P, _R]) -> Callable[_P, _R]:
        @functools.wraps(function)
        def guarded(*args: _P.args, **kwargs: _P.kwargs) -> _R:
            try:
                return function(*args, **kwargs)
            except MemoryError as error:
                if isinstance(error, OutOfMemoryError):
                    raise
                cause = f" ({error})" if str(error) else ""
                raise OutOfMemoryError(f"out of memory during {what}{cause}", hint=hint) from None

        return guarded

    return decorate
