"""Request bodies (bytes) -> validated request models, in time linear in the body's size
and with a bounded number of errors.

pydantic reports every wrong item of a list: a 4 MiB body ``{"evidence": [1, 1, ...]}``
makes two million errors and took seconds to refuse. Here the body is parsed with
:func:`json.loads`, then a cheap look at its shape (unknown fields, list items that are
not strings) stops at the first ``max_errors`` problems; only a body of the right shape
reaches pydantic, which then validates it in one quick pass.

Parsing itself is bounded too: no request holds more numbers than it has fields, nor
more than a few lists and objects, so a body of millions of tiny numbers, lists or
objects (building them took up to 2 s for 4 MiB) is refused as soon as that is clear.
"""

from __future__ import annotations

import difflib
import json
import re
import types
import typing
from collections.abc import Mapping, Sequence
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from mlncla.service.inputs import ServiceInputError

__all__ = ["MAX_ERRORS", "RequestSchemaError", "decode_body"]

MAX_ERRORS = 5  # problems reported per request
MAX_CONTAINERS = 64  # lists and objects in one request body (a request has a few)

# A JSON string, or a bracket outside strings.
_TOKEN = re.compile(rb'"(?:[^"\\]|\\.)*"|[\[{]')

Model = TypeVar("Model", bound=BaseModel)


class RequestSchemaError(ServiceInputError):
    """A request body that is not JSON or does not match its schema (HTTP 422)."""


def decode_body(model: type[Model], body: bytes, max_errors: int = MAX_ERRORS) -> Model:
    """The request ``model`` a JSON body holds.

    Raises
    ------
    RequestSchemaError
        The body is not JSON, or does not match the schema (at most ``max_errors``
        problems are listed, each as ``body.<field>[.<item>]: <what is wrong>``).

    Examples
    --------
    >>> from mlncla.service.schemas import QueryRequest
    >>> decode_body(QueryRequest, b'{"evidence": ["IsA(Cup, Container)"]}').evidence
    ['IsA(Cup, Container)']
    >>> decode_body(QueryRequest, b'{"evidence": [1, "IsA(Cup, Container)", 2]}')
    Traceback (most recent call last):
    ...
    mlncla.service.decode.RequestSchemaError: the request does not match the schema: body.evidence.0: Input should be a valid string; body.evidence.2: Input should be a valid string
    hint: see the request schemas at /docs
    """  # noqa: E501
    numbers = [0]

    def number(text: str) -> float:
        numbers[0] += 1
        if numbers[0] > len(model.model_fields):
            raise _TooManyError("numbers than the request has fields")
        return float(text) if any(c in text for c in ".eE") else int(text)

    try:
        _count_containers(body)
        data = json.loads(body, parse_int=number, parse_float=number) if body.strip() else None
    except _TooManyError as error:
        raise _schema_error(
            [f"body: more {error} (lists hold strings: one atom, name or formula per item)"],
            max_errors,
        ) from None
    except RecursionError:
        raise _schema_error(["body: nested too deeply"], max_errors) from None
    except ValueError as error:  # JSONDecodeError, UnicodeDecodeError, too many digits
        raise _schema_error([f"body: not valid JSON: {error}"], max_errors) from None
    if not isinstance(data, dict):
        problem = f"body: Input should be a JSON object, got {_kind(data)}"
        raise _schema_error([problem], max_errors)
    problems = _shape_problems(model, data, max_errors)
    if problems:
        unknown = [key for key in data if key not in model.model_fields][:max_errors]
        raise _schema_error(problems, max_errors, hints=_field_hints(model, unknown))
    try:
        return model.model_validate(data)
    except ValidationError as error:
        errors = error.errors(include_url=False)[:max_errors]
        raise _schema_error(
            [f"body.{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in errors],
            max_errors,
            more=error.error_count() > max_errors,
            hints=[h for e in errors if (h := suggestion(e)) is not None],
        ) from None


class _TooManyError(Exception):
    pass


def _count_containers(body: bytes) -> None:
    """Raise :class:`_TooManyError` if the body has more lists and objects than a request."""
    if body.count(b"[") + body.count(b"{") <= MAX_CONTAINERS:
        return  # the brackets in strings included: no need to look closer
    found = 0
    for match in _TOKEN.finditer(body):
        if match.end() - match.start() == 1:  # a bracket, not a string
            found += 1
            if found > MAX_CONTAINERS:
                raise _TooManyError(f"than {MAX_CONTAINERS} lists and objects")


def _shape_problems(model: type[BaseModel], data: dict[str, Any], limit: int) -> list[str]:
    """Unknown fields and non-string items of string lists, the first ``limit`` of them."""
    problems = []
    for key in data:
        if key not in model.model_fields:
            problems.append(f"body.{key}: Extra inputs are not permitted")
            if len(problems) > limit:  # one more than shown: "and more"
                return problems
    for name in _string_lists(model):
        value = data.get(name)
        if not isinstance(value, list):
            continue
        for position, item in enumerate(value):
            if len(problems) > limit:
                return problems
            if type(item) is not str:
                problems.append(f"body.{name}.{position}: Input should be a valid string")
    return problems


def _string_lists(model: type[BaseModel]) -> list[str]:
    """The fields whose type allows a list of strings (possibly in a union)."""
    found = []
    for name, info in model.model_fields.items():
        annotation = info.annotation
        options = (
            typing.get_args(annotation)
            if typing.get_origin(annotation) in (typing.Union, types.UnionType)
            else (annotation,)
        )
        if any(_is_string_list(option) for option in options):
            found.append(name)
    return found


def _is_string_list(annotation: Any) -> bool:
    if typing.get_origin(annotation) is not list:
        return False
    (item,) = typing.get_args(annotation)
    if typing.get_origin(item) is typing.Annotated:
        item = typing.get_args(item)[0]
    return item is str


def _kind(value: Any) -> str:
    return {dict: "an object", list: "an array", str: "a string", type(None): "nothing"}.get(
        type(value), "a number" if isinstance(value, int | float) else type(value).__name__
    )


def _field_hints(model: type[BaseModel], unknown: list[str]) -> list[str]:
    """``methd: did you mean 'method'?`` for each unknown field close to a known one."""
    hints = []
    for key in unknown:
        guess = difflib.get_close_matches(key, list(model.model_fields), n=1)
        if guess:
            hints.append(f"{key}: did you mean {guess[0]!r}?")
    return hints


def suggestion(error: Mapping[str, Any]) -> str | None:
    """``did you mean 'mcsat'?`` for a pydantic error on a value outside a ``Literal``
    (the allowed values are in its context), else None.

    >>> suggestion({"type": "literal_error", "loc": ("method",), "input": "mc-sat",
    ...             "ctx": {"expected": "'auto', 'exact', 'mcsat', 'gibbs' or 'map'"}})
    "method: did you mean 'mcsat'?"
    """
    if error.get("type") not in ("literal_error", "enum") or not isinstance(
        error.get("input"), str
    ):
        return None
    allowed = re.findall(r"'([^']*)'", str(error.get("ctx", {}).get("expected", "")))
    guess = difflib.get_close_matches(error["input"], allowed, n=1)
    if not guess:
        return None
    where = ".".join(str(p) for p in error.get("loc", ()) if p != "body")
    return f"{where}: did you mean {guess[0]!r}?"


def _schema_error(
    problems: list[str], limit: int, *, more: bool = False, hints: Sequence[str] = ()
) -> RequestSchemaError:
    text = "; ".join(problems[:limit])
    if more or len(problems) > limit:
        text += "; and more (only the first are listed)"
    return RequestSchemaError(
        "the request does not match the schema: " + text,
        hint="; ".join([*hints, "see the request schemas at /docs"]),
    )
