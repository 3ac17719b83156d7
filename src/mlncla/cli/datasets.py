"""``mlncla datasets [NAME]``: where the bundled data and example models are."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from mlncla.cli.commands import HELP
from mlncla.datasets import dataset_names, dataset_path
from mlncla.errors import MlnclaError

__all__ = ["register"]


def register(commands: Any) -> None:
    """Add ``mlncla datasets`` to ``commands`` (argparse's sub-parsers), its handler as the ``run``
    default."""
    parser = commands.add_parser(
        "datasets",
        help=HELP["datasets"],
        description="List the bundled datasets and example models with their folders, or "
        'print one folder (for scripts: cd "$(mlncla datasets examples)").',
    )
    parser.add_argument("name", nargs="?", help="print only this dataset's folder")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    names = dataset_names()
    if args.name is None:
        width = max(map(len, names))
        for name in names:
            print(f"{name:<{width}}  {dataset_path(name)}")
        return 0
    if args.name not in names:
        raise MlnclaError(
            f"no bundled dataset {args.name!r}",
            hint=f"the bundled ones: {', '.join(names)}",
        )
    sys.stdout.write(f"{dataset_path(args.name)}\n")
    return 0
