"""Alchemy flags mlncla does not read: an error naming the flag, not argparse's guess.

argparse reads ``-maxSeconds 10`` as ``-m -a -xSeconds`` (single-dash letters combine)
and answers "argument -a: ignored explicit argument 'xSeconds'". Alchemy's command lines
are multi-letter single-dash flags, so before parsing, each such flag the command does
not know is refused by name, with what to use instead where there is something.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Iterator, Sequence

from mlncla.errors import MlnclaError

__all__ = ["UsageError", "check_flags"]

_FLAG = re.compile(r"-[A-Za-z][A-Za-z0-9]+")

# What an Alchemy user should write instead (the flags mlncla reads are in --help).
_ADVICE = {
    "-maxSeconds": "sampling is bounded by a count, not a time: use --samples N "
    "(Alchemy's -maxSteps)",
    "-numChains": "use --chains N",
    "-burnMaxSteps": "use --burn-in N",
    "-burnMinSteps": "use --burn-in N",
    "-minSteps": "use --samples N (Alchemy's -maxSteps)",
    "-lazy": "mlncla grounds eagerly, within --max-ground-literals N",
    "-mwsMaxSteps": "--method map runs MaxWalkSAT with its own step budget",
    "-tries": "--method map runs MaxWalkSAT with its own restarts",
    "-numStepsEveryMCSat": "MC-SAT's SampleSAT step budget is not an option",
    "-bp": "belief propagation is not implemented: use --method auto (exact where it can)",
    "-efbp": "belief propagation is not implemented: use --method auto (exact where it can)",
}


class UsageError(MlnclaError, ValueError):
    """A command line mlncla does not take (exit status 2)."""


def _actions(parser: argparse.ArgumentParser) -> Iterator[argparse.Action]:
    for action in parser._actions:
        yield action
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                yield from _actions(sub)


def check_flags(parser: argparse.ArgumentParser, command: str, argv: Sequence[str]) -> None:
    """Refuse a multi-letter single-dash flag (Alchemy's style) that ``command`` does
    not know, before argparse misreads it.

    Raises
    ------
    UsageError
        Naming the flag, with what to use instead.

    Examples
    --------
    >>> parser = argparse.ArgumentParser(prog="mlncla infer")
    >>> _ = parser.add_argument("-m", action="store_true")
    >>> check_flags(parser, "infer", ["-m", "-q", "Smokes"])
    >>> check_flags(parser, "infer", ["-maxSeconds", "10"])
    Traceback (most recent call last):
    ...
    mlncla.cli.flags.UsageError: mlncla infer does not take Alchemy's -maxSeconds
    hint: sampling is bounded by a count, not a time: use --samples N (Alchemy's -maxSteps)
    """
    known: set[str] = set()
    valued: set[str] = set()  # options that take a value, which may be attached: -qSmokes
    for action in _actions(parser):
        known.update(action.option_strings)
        if action.nargs != 0:
            valued.update(action.option_strings)
    for token in argv:
        if token == "--":
            break
        flag = token.split("=", 1)[0]
        if not _FLAG.fullmatch(flag) or flag in known or flag[:2] in valued:
            continue
        raise UsageError(
            f"mlncla {command} does not take Alchemy's {flag}",
            hint=_ADVICE.get(flag, f"see 'mlncla {command} --help' for the options it reads"),
        )
