"""The ``mlncla`` command line. Only this package (and ``experiments``) prints."""

from __future__ import annotations

import argparse
import gc
import importlib
import os
import sys
from collections.abc import Sequence

from mlncla.cli.blas import pin_openblas
from mlncla.cli.commands import COMMANDS
from mlncla.cli.flags import UsageError, check_flags
from mlncla.errors import ConvergenceError, MlnclaError
from mlncla.version import __version__

__all__ = ["build_parser", "main"]


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser, with the full options of ``command`` (of every subcommand if None);
    the others are listed by name and help only, without importing their modules."""
    parser = argparse.ArgumentParser(
        prog="mlncla",
        description="Markov logic networks with cumulative learning (MLN-CLA).",
    )
    parser.add_argument("--version", action="version", version=f"mlncla {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module, text) in COMMANDS.items():
        if command is None or name == command:
            importlib.import_module(module).register(commands)
        else:
            commands.add_parser(name, help=text, add_help=False)
    return parser


def _command(argv: Sequence[str]) -> str:
    """The subcommand a command line names ('' if none: ``mlncla --help``)."""
    for arg in argv:
        if arg in COMMANDS:
            return arg
        if not arg.startswith("-"):
            break
    return ""


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 ok, 1 bad input, 2 bad usage, 3 not
    converged under ``--strict``)."""
    argv_given = argv
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        # (building a command's parser may already say that an optional extra is missing)
        command = _command(argv)
        if argv_given is None:
            pin_openblas(argv)  # before numpy is imported (cli/blas.py)
        if argv_given is None:
            # The process is this command (the console script, python -m mlncla): its
            # dataclasses' methods come compiled from the user's cache (code_cache), and
            # what the imports make lives as long as the process: the cyclic collector
            # does not run while they are made, and is told to leave them alone at each
            # of its later full runs (and at exit) (4 % of the instructions of 'infer' on
            # a cached model).
            from mlncla.cli.code_cache import kept_dataclass_code

            gc.disable()
            try:
                with kept_dataclass_code():
                    parser = build_parser(command)
            finally:
                gc.freeze()
                gc.enable()
        else:
            parser = build_parser(command)
        if command:
            check_flags(parser, command, argv)
        args = parser.parse_args(argv)
        status: int = args.run(args)
    except UsageError as error:
        # (argparse's own usage errors exit with 2 too)
        print(f"error: {error}", file=sys.stderr)
        return 2
    except ConvergenceError as error:
        # (its own status: the input was fine, the answer is not trustworthy)
        print(f"error: {error}", file=sys.stderr)
        return 3
    except MlnclaError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    except MemoryError as error:
        # (the library turns its own into OutOfMemoryError; this catches the rest)
        detail = f" ({error})" if str(error) else ""
        print(
            f"error: out of memory{detail}\nhint: ask for less (add evidence, lower "
            "--max-ground-literals / --max-ground-atoms to be refused up front)",
            file=sys.stderr,
        )
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (e.g. '| head'): stop quietly.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
