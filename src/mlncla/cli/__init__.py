"""The ``mlncla`` command line. Only this package (and ``experiments``) prints."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from mlncla.errors import MlnclaError
from mlncla.version import __version__

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    from mlncla.cli import check, experiment, infer, kb, learn, learn_structure, serve

    parser = argparse.ArgumentParser(
        prog="mlncla",
        description="Markov logic networks with cumulative learning (MLN-CLA).",
    )
    parser.add_argument("--version", action="version", version=f"mlncla {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    check.register(commands)
    infer.register(commands)
    learn.register(commands)
    learn_structure.register(commands)
    kb.register(commands)
    serve.register(commands)
    experiment.register(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 ok, 1 bad input, 2 bad usage)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        status: int = args.run(args)
    except MlnclaError as error:
        print(f"error: {error}", file=sys.stderr)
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
