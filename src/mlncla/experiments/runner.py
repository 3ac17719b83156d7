"""Independent runs in parallel: joblib processes (``jobs``) or a Dask cluster (``scheduler``).

Both paths call the same run function with the same (config, run index) arguments, so
the results are identical for the same seed whatever executes them. A progress bar over
runs goes to stderr when it is a terminal; otherwise (a run in the background, its stderr
in a log) a line says how many runs are done, at most every ``LOG_SECONDS``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from joblib import Parallel, delayed, parallel_config
from tqdm import tqdm

__all__ = ["LOG_SECONDS", "run_all"]

LOG_SECONDS = 60.0

C = TypeVar("C")


def run_all(
    function: Callable[[C, int], dict[str, Any]],
    config: C,
    runs: Sequence[int],
    *,
    jobs: int = 1,
    scheduler: object | None = None,
    progress: bool | None = None,
    description: str = "runs",
) -> list[dict[str, Any]]:
    """``[function(config, run) for run in runs]``, in parallel, in order.

    ``scheduler`` is a Dask scheduler address (``"tcp://host:8786"``) or a
    ``distributed.Client``; without it ``jobs`` local processes are used (1: in-process).
    """
    show = sys.stderr.isatty() if progress is None else progress
    tasks = (delayed(function)(config, run) for run in runs)
    bar: tqdm[Any] | _LogLines = (
        tqdm(total=len(runs), desc=description, file=sys.stderr)
        if show
        else _LogLines(len(runs), description, quiet=progress is False)
    )
    results: list[dict[str, Any]] = []
    try:
        if scheduler is not None:
            from distributed import Client

            client = (
                scheduler if isinstance(scheduler, Client) else Client(scheduler)  # type: ignore[no-untyped-call]
            )
            try:
                with parallel_config(backend="dask"):
                    for result in Parallel(return_as="generator")(tasks):
                        results.append(result)
                        bar.update()
            finally:
                if client is not scheduler:
                    client.close()  # type: ignore[no-untyped-call]
        elif jobs == 1:
            for run in runs:
                results.append(function(config, run))
                bar.update()
        else:
            for result in Parallel(n_jobs=jobs, return_as="generator")(tasks):
                results.append(result)
                bar.update()
    finally:
        bar.close()
    return results


class _LogLines:
    """The progress as plain lines on stderr: ``noise: 12 of 20 runs done after 13 min 40 s``,
    at most every ``LOG_SECONDS`` (none for a run shorter than that, none if ``quiet``)."""

    def __init__(self, total: int, description: str, *, quiet: bool) -> None:
        self.total, self.description, self.quiet = total, description, quiet
        self.done = 0
        self.started = self.said = time.monotonic()

    def update(self) -> None:
        self.done += 1
        now = time.monotonic()
        if self.quiet or now - self.said < LOG_SECONDS:
            return
        self.said = now
        minutes, seconds = divmod(int(now - self.started), 60)
        print(
            f"{self.description}: {self.done} of {self.total} runs done after "
            f"{minutes} min {seconds} s",
            file=sys.stderr,
            flush=True,
        )

    def close(self) -> None:
        """Nothing to close (the same calls as a tqdm bar)."""
