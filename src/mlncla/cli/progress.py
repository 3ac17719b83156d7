"""Progress bars on stderr (only when it is a terminal), as ``progress(done, total)``."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from tqdm import tqdm

__all__ = ["Progress", "kernel_build_bar", "progress_bar"]


class Progress(Protocol):
    """A progress callback: ``done`` of ``total`` units (None: unknown), with an optional
    ``note`` shown after the bar."""

    def __call__(self, done: int, total: int | None, note: str = "") -> None: ...


@contextmanager
def progress_bar(description: str, *, unit: str = "it") -> Iterator[Progress]:
    """``update(done, total, note="")``; the bar appears at the first update."""
    shown: list[tqdm[Any]] = []  # the bar, once there is one
    enabled = sys.stderr.isatty()

    def update(done: int, total: int | None, note: str = "") -> None:
        if not enabled:
            return
        if not shown:
            from tqdm import tqdm  # imported with the first bar: 0.1 s less per command

            shown.append(
                tqdm(total=total, desc=description, file=sys.stderr, leave=False, unit=unit)
            )
        bar = shown[0]
        bar.n = done
        if note:
            bar.set_postfix_str(note, refresh=False)
        bar.refresh()

    try:
        yield update
    finally:
        for bar in shown:
            bar.close()


@contextmanager
def kernel_build_bar() -> Iterator[None]:
    """While in the block, a query that waits for the sampling kernels' build (once after
    an install: about half a minute) shows how far the build is."""
    from mlncla.inference.kernel_build import watching_build

    description = "compiling the sampling kernels (once after an install)"
    with progress_bar(description, unit=" drivers") as bar, watching_build(bar):
        yield
