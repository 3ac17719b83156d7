"""Argument types shared by the subcommands.

List-valued options take comma-separated values and may be repeated, as Alchemy's
(``-e a.db,b.db`` and ``-e a.db -e b.db`` are the same).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import os
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from mlncla.errors import MlnclaError, OutputFileError, SemanticError
from mlncla.grounding import GroundingOptions
from mlncla.options import OneOf, rules_of

__all__ = [
    "add_atom_limit",
    "add_option",
    "check_output",
    "model_path",
    "option_default",
    "path_list",
    "predicate_list",
    "print_answer",
    "write_output",
    "writing",
]


def option_default(owner: type, name: str) -> Any:
    """The default of field ``name`` of the options class ``owner``.

    >>> option_default(GroundingOptions, "merge_formulas")
    False
    """
    for field in dataclasses.fields(owner):
        if field.name == name:
            if field.default_factory is not dataclasses.MISSING:
                return field.default_factory()
            return field.default
    raise KeyError(f"{owner.__name__} has no option {name!r}")


def add_option(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup,
    *flags: str,
    owner: type,
    name: str,
    help: str,
    **settings: Any,
) -> argparse.Action:
    """An argument for option ``name`` of ``owner`` (an options class): its default,
    and its choices where the option's rule is :class:`~mlncla.options.OneOf`, are read
    from there, so the CLI cannot drift from the library. ``help`` may say
    ``%(default)s``. The action remembers its source (``action.option_source``), which
    the tests compare.
    """
    default = option_default(owner, name)
    rule = rules_of(owner).get(name)
    takes_value = settings.get("action") not in ("store_true", "store_false", "store_const")
    if isinstance(rule, OneOf) and takes_value and "choices" not in settings:
        settings["choices"] = [v for v in rule.values if v is not None]
    if isinstance(default, tuple):
        default = list(default)  # (extended by action="extend")
    action = parser.add_argument(*flags, default=default, help=help, **settings)
    action.option_source = (owner, name)  # type: ignore[attr-defined]
    return action


def predicate_list(text: str) -> list[str]:
    """``"Smokes, Cancer"`` -> ``["Smokes", "Cancer"]`` (for ``-q/--query``)."""
    return [name.strip() for name in text.split(",") if name.strip()]


def path_list(text: str) -> list[Path]:
    """``"a.db,b.db"`` -> ``[Path("a.db"), Path("b.db")]`` (Alchemy's ``-e``, ``-t``)."""
    return [Path(name.strip()) for name in text.split(",") if name.strip()]


def add_model_arguments(parser: argparse.ArgumentParser) -> None:
    """``MODEL.mln``, or Alchemy's ``-i MODEL.mln`` (read back by :func:`model_path`)."""
    parser.add_argument(
        "model", type=Path, nargs="?", metavar="MODEL.mln", help="the model (Alchemy's .mln)"
    )
    parser.add_argument(
        "-i",
        "--input",
        type=path_list,
        action="extend",
        default=[],
        metavar="MODEL.mln",
        help="the model, instead of MODEL.mln (Alchemy's -i)",
    )


def model_path(positional: Path | None, flagged: list[Path]) -> Path:
    """The one model file, given as ``MODEL.mln`` or as Alchemy's ``-i MODEL.mln``.

    Raises
    ------
    SemanticError
        None given, or more than one.
    """
    given = ([positional] if positional is not None else []) + flagged
    if not given:
        raise SemanticError(
            "no model given", hint="pass MODEL.mln (or -i MODEL.mln, as Alchemy's command line)"
        )
    if len(given) > 1:
        raise SemanticError(
            f"one model file is read, got {len(given)}: {', '.join(map(str, given))}",
            hint="merge them into one file with '#include \"other.mln\"' lines",
        )
    return given[0]


def add_world_arguments(parser: argparse.ArgumentParser, *, alchemy_names: bool = False) -> None:
    """``--closed-world`` and ``--open-world`` (read as ``args.closed_world`` and
    ``args.open_world``, lists of predicate names); ``alchemy_names`` adds Alchemy's
    ``-cw`` / ``-ow``."""
    for world, meaning in (
        ("closed", "are false (absent means false; not query predicates)"),
        ("open", "are unknown and summed over"),
    ):
        names = (f"-{world[0]}w",) if alchemy_names else ()
        parser.add_argument(
            *names,
            f"--{world}-world",
            type=predicate_list,
            action="extend",
            default=[],
            metavar="PRED[,PRED]",
            help=f"evidence predicates whose unlisted atoms {meaning}",
        )


def add_atom_limit(parser: argparse.ArgumentParser) -> None:
    """``--max-ground-atoms N`` (read as ``args.max_ground_atoms``)."""
    add_option(
        parser,
        "--max-ground-atoms",
        owner=GroundingOptions,
        name="max_atoms",
        type=int,
        metavar="N",
        help="refuse a table of more than N ground atoms (every atom of every predicate; "
        "default %(default)s), checked before it is allocated",
    )


def check_output(path: Path) -> Path:
    """``path`` if a result can be written there, checked before the computation so that
    no work is lost on a typo. Missing directories are not created (as Alchemy): a
    mistyped directory would silently collect results.

    Raises
    ------
    OutputFileError
        The path is a directory, or its directory is missing, not a directory or not
        writable; the message names the path and the fix.
    """
    try:
        _check_output(path)
    except OSError as error:  # the OS refuses the name itself (too long)
        if isinstance(error, MlnclaError):
            raise
        raise OutputFileError(
            f"cannot write {path}: {error.strerror or error}",
            hint="use a shorter path (at most 255 bytes per name)",
        ) from None
    return path


def _check_output(path: Path) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise OutputFileError(
            f"cannot write {path}: it is a directory",
            hint=f"name a file inside it, e.g. {path / 'result.txt'}",
        )
    if not parent.exists():
        raise OutputFileError(
            f"cannot write {path}: the directory {parent} does not exist",
            hint=f"create it first (mkdir -p {parent}) or write somewhere else",
        )
    if not parent.is_dir():
        raise OutputFileError(
            f"cannot write {path}: {parent} is not a directory",
            hint="choose an output path inside a directory",
        )
    if not os.access(parent, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise OutputFileError(
            f"cannot write {path}: permission denied",
            hint="write somewhere you may write, or change the permissions",
        )


@contextlib.contextmanager
def writing(path: Path) -> Iterator[None]:
    """Around the writing of ``path``: a failure (full disk, a race with the checks of
    :func:`check_output`) becomes an :class:`OutputFileError` naming the path.

    Raises
    ------
    OutputFileError
    """
    try:
        yield
    except OSError as error:
        if isinstance(error, MlnclaError):
            raise
        raise OutputFileError(
            f"cannot write {path}: {error.strerror or error}",
            hint="check the path, its permissions and the free disk space",
        ) from None


def write_output(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path``, as :func:`writing` says.

    Raises
    ------
    OutputFileError
    """
    with writing(path):
        path.write_text(text, encoding="utf-8")


def print_answer(
    text: str, output: Path | None, warnings: Sequence[str], notes: Sequence[str] = ()
) -> None:
    """Write a query's answer to ``output`` (stdout if None), then each warning on stderr
    and each note (an explanation) on stderr -- on stdout if the answer went to a file, so
    that stdout holds only the answer when it is redirected.

    Raises
    ------
    OutputFileError
    """
    if output is not None:
        write_output(output, text)
    else:
        sys.stdout.write(text)
    for warning in warnings:
        print(f"warning: {warning}", file=sys.stderr)
    for note in notes:
        print(note, file=sys.stderr if output is None else sys.stdout)
