"""One way to validate options objects, one error type, one sentence shape.

Every options object of the API (``InferenceOptions``, ``LearningOptions``,
``GroundingOptions``, ``StructureOptions``, ``LearnerConfig``, ``StoreOptions``, ...) is a
frozen dataclass that calls :func:`validate` with a rule per field, so a bad value always
reads the same way, naming the owner, the option, what is allowed and what was given:

>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class ToyOptions:
...     method: str = "exact"
...     samples: int = 100
...     def __post_init__(self) -> None:
...         validate(self, method=OneOf("exact", "mcsat"), samples=Integer(low=1))
>>> ToyOptions(samples=0)
Traceback (most recent call last):
...
mlncla.options.OptionError: ToyOptions.samples must be an integer >= 1, got 0
>>> ToyOptions(method="mc-sat")
Traceback (most recent call last):
...
mlncla.options.OptionError: ToyOptions.method must be one of 'exact', 'mcsat', got 'mc-sat'
hint: did you mean 'mcsat'?
"""

from __future__ import annotations

import difflib
import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import Any, TypeVar

from mlncla.errors import MlnclaError

__all__ = [
    "AnyOf",
    "Each",
    "Flag",
    "InstanceOf",
    "Integer",
    "OneOf",
    "OptionError",
    "Real",
    "Rule",
    "resolve",
    "rules_of",
    "sequence",
    "validate",
]

Options = TypeVar("Options")


class OptionError(MlnclaError, ValueError):
    """An option outside its allowed values."""


class Rule(ABC):
    """What one option may be."""

    @abstractmethod
    def allows(self, value: Any) -> bool:
        """Whether the option may take ``value``."""

    @abstractmethod
    def describe(self) -> str:
        """The allowed values in words, to follow "must be" in an error message."""

    def hint(self, value: Any) -> str | None:
        """A suggestion for fixing a refused ``value``, or None (the default: no hint)."""
        return None


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _bounds(
    low: float | None, high: float | None, *, open_low: bool = False, open_high: bool = False
) -> str:
    if low is not None and high is not None:
        return f" in {'(' if open_low else '['}{low}, {high}{')' if open_high else ']'}"
    if low is not None:
        return f" {'>' if open_low else '>='} {low}"
    if high is not None:
        return f" {'<' if open_high else '<='} {high}"
    return ""


@dataclass(frozen=True)
class Integer(Rule):
    """An integer (``bool`` excluded) in ``low..high``, both included; None if ``optional``."""

    low: int | None = None
    high: int | None = None
    optional: bool = False  # None allowed

    def allows(self, value: Any) -> bool:
        """Whether ``value`` is an integer within the bounds (or None when optional)."""
        if value is None:
            return self.optional
        return (
            _is_int(value)
            and (self.low is None or value >= self.low)
            and (self.high is None or value <= self.high)
        )

    def describe(self) -> str:
        """The allowed values in words: ``an integer >= 1``, ``an integer in 1..4``."""
        if self.low is not None and self.high is not None:
            text = f"an integer in {self.low}..{self.high}"
        else:
            text = "an integer" + _bounds(self.low, self.high)
        return text + " or None" if self.optional else text


@dataclass(frozen=True)
class Real(Rule):
    """A number (int or float; ``bool`` and NaN excluded) within the bounds, which
    ``open_low``/``open_high`` exclude; None if ``optional``."""

    low: float | None = None
    high: float | None = None
    open_low: bool = False  # low itself excluded
    open_high: bool = False  # high itself excluded
    optional: bool = False

    def allows(self, value: Any) -> bool:
        """Whether ``value`` is a number within the bounds (or None when optional)."""
        if value is None:
            return self.optional
        if not (_is_int(value) or isinstance(value, float)) or math.isnan(value):
            return False
        if self.low is not None and (value <= self.low if self.open_low else value < self.low):
            return False
        above = self.high is not None and (
            value >= self.high if self.open_high else value > self.high
        )
        return not above

    def describe(self) -> str:
        """The allowed values in words: ``a number in (0, 1]``, ``a number >= 0``."""
        bounds = _bounds(self.low, self.high, open_low=self.open_low, open_high=self.open_high)
        text = "a number" + bounds
        return text + " or None" if self.optional else text


class OneOf(Rule):
    """One of the given values, compared by value and by type (``1`` is not ``True``)."""

    def __init__(self, *values: Any) -> None:
        self.values = values

    def allows(self, value: Any) -> bool:
        """Whether ``value`` equals one of the values and has its type."""
        return any(value == v and type(value) is type(v) for v in self.values)

    def describe(self) -> str:
        """The allowed values in words: ``one of 'exact', 'mcsat'``."""
        return "one of " + ", ".join(repr(v) for v in self.values)

    def hint(self, value: Any) -> str | None:
        """The closest allowed string to a string ``value`` (``did you mean 'mcsat'?``), or None."""
        names = [v for v in self.values if isinstance(v, str)]
        if not isinstance(value, str):
            return None
        guess = difflib.get_close_matches(value, names, n=1)
        return f"did you mean {guess[0]!r}?" if guess else None


class InstanceOf(Rule):
    """An instance of ``kind`` (or None if ``optional``)."""

    def __init__(self, kind: type, *, optional: bool = False) -> None:
        self.kind = kind
        self.optional = optional

    def allows(self, value: Any) -> bool:
        """Whether ``value`` is an instance of ``kind`` (or None when optional)."""
        return (value is None and self.optional) or isinstance(value, self.kind)

    def describe(self) -> str:
        """The allowed values in words: ``a Signature``, ``a Path or None``."""
        text = f"a {self.kind.__name__}"
        return text + " or None" if self.optional else text


class Each(Rule):
    """A sequence whose every item the inner rule allows (``nonempty``: at least one)."""

    def __init__(self, item: Rule, *, nonempty: bool = False) -> None:
        self.item = item
        self.nonempty = nonempty

    def allows(self, value: Any) -> bool:
        """Whether ``value`` is a tuple or list (not a string) whose every item is allowed."""
        if isinstance(value, str) or not isinstance(value, tuple | list):
            return False
        return (len(value) > 0 or not self.nonempty) and all(self.item.allows(v) for v in value)

    def describe(self) -> str:
        """The allowed values in words: ``one or more of: an integer >= 1``."""
        many = "one or more" if self.nonempty else "any number"
        return f"{many} of: {self.item.describe()}"

    def hint(self, value: Any) -> str | None:
        """For a string, how to write a one-item tuple; else the first refused item's hint."""
        if isinstance(value, str):
            return f"a string is not a sequence: write ({value!r},)"
        if isinstance(value, tuple | list):
            for v in value:
                if not self.item.allows(v):
                    return self.item.hint(v)
        return None


class AnyOf(Rule):
    """Allowed by any of the rules."""

    def __init__(self, *rules: Rule) -> None:
        self.rules = rules

    def allows(self, value: Any) -> bool:
        """Whether any of the rules allows ``value``."""
        return any(rule.allows(value) for rule in self.rules)

    def describe(self) -> str:
        """The rules' descriptions joined by ``or``."""
        return " or ".join(rule.describe() for rule in self.rules)


class Flag(Rule):
    """A ``bool``: ``True`` or ``False`` (not 0 or 1)."""

    def allows(self, value: Any) -> bool:
        """Whether ``value`` is a ``bool``."""
        return isinstance(value, bool)

    def describe(self) -> str:
        """The allowed values in words: ``True or False``."""
        return "True or False"


def sequence(
    value: Any, name: str, *, of: str = "names", hint: str | None = None
) -> tuple[Any, ...]:
    """``value`` as a tuple, where a sequence is expected: a bare ``str`` is refused at
    once (iterated, it would be split into one-character "names").

    Every entry point that takes a sequence of names, atoms or databases checks it
    here, so a bare string always reads the same way.

    Parameters
    ----------
    value
        A list, tuple or other iterable.
    name
        How the caller spells the argument (``"LearnerConfig.query"``, ``"query"``).
    of
        What the items are (for the message).
    hint
        The fix to suggest for a string (default: ``name=[value]``).

    Raises
    ------
    OptionError
        ``value`` is a string (or bytes), or not iterable.

    Examples
    --------
    >>> sequence(["Smokes", "Cancer"], "query")
    ('Smokes', 'Cancer')
    >>> sequence("Cancer", "query", of="predicate names")
    Traceback (most recent call last):
    ...
    mlncla.options.OptionError: query must be a sequence of predicate names, got the string 'Cancer'
    hint: write query=['Cancer'] (a string is not split into names)
    """
    if isinstance(value, str | bytes):
        raise OptionError(
            f"{name} must be a sequence of {of}, got the string {value!r}",
            hint=hint
            or f"write {name.rsplit('.', 1)[-1]}=[{value!r}] (a string is not split into names)",
        )
    try:
        return tuple(value)
    except TypeError:
        raise OptionError(
            f"{name} must be a sequence of {of}, got {type(value).__name__} {value!r}",
            hint=f"write {name.rsplit('.', 1)[-1]}=[...]",
        ) from None


# The rules each options class validates with, recorded on first use so that the CLI
# can read choices (``OneOf.values``) from the one place they are defined.
_RULES: dict[type, dict[str, Rule]] = {}


def rules_of(kind: type) -> dict[str, Rule]:
    """The rules ``kind`` (an options class) validates its fields with.

    >>> from mlncla.learning.options import LearningOptions
    >>> rules_of(LearningOptions)["method"].describe()
    "one of 'generative', 'discriminative'"
    """
    if kind not in _RULES:
        kind()  # its __post_init__ calls validate, which records them
    return dict(_RULES.get(kind, {}))


def validate(options: object, **rules: Rule) -> None:
    """Check each named field of ``options`` against its rule.

    Raises
    ------
    OptionError
        ``<Owner>.<name> must be <allowed>, got <value>`` for the first field that fails.
    """
    owner = type(options).__name__
    _RULES.setdefault(type(options), {}).update(rules)
    for name, rule in rules.items():
        value = getattr(options, name)
        if not rule.allows(value):
            raise OptionError(
                f"{owner}.{name} must be {rule.describe()}, got {value!r}",
                hint=rule.hint(value),
            )


def resolve(kind: type[Options], options: Options | None, overrides: Mapping[str, Any]) -> Options:
    """``options`` (default: ``kind()``) with ``overrides`` applied, validated once.

    Entry points take ``options=`` and, as a shorthand, the same names as keywords:
    ``infer(mln, ev, query=q, samples=500)`` is ``options=InferenceOptions(samples=500)``.

    Raises
    ------
    OptionError
        An override that is no option of ``kind`` (with the closest name), or a bad value.
    """
    names = [f.name for f in fields(kind)]  # type: ignore[arg-type]
    for name in overrides:
        if name not in names:
            guess = difflib.get_close_matches(name, names, n=1)
            raise OptionError(
                f"{kind.__name__} has no option {name!r}",
                hint=f"did you mean {guess[0]!r}?" if guess else f"options: {', '.join(names)}",
            )
    base = kind() if options is None else options
    if not isinstance(base, kind):
        raise OptionError(
            f"options must be a {kind.__name__}, got {type(base).__name__}",
            hint=f"pass options={kind.__name__}(...)",
        )
    return replace(base, **overrides) if overrides else base  # type: ignore[type-var]
