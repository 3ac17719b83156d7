"""Compile every sampling kernel into numba's cache: the background build.

    python -m mlncla.inference.kernel_build

:mod:`mlncla.inference.kernels` starts this, once, when a sampled query finds the kernels
missing from the cache (the first use after an install or upgrade). It runs each driver
-- MC-SAT with and without its Gibbs sweep and from a MaxWalkSAT start, Gibbs, MaxWalkSAT,
parallel tempering over both -- on a small network with hard and soft formulas and an
exactly-one block, so that numba compiles the kernels for the argument types every query
passes, and saves them.

It holds an exclusive lock on ``mlncla-kernels.lock`` in the cache directory: a second
build started meanwhile returns at once, and processes waiting for the cache see the lock.
:func:`start_build` takes the lock in a small launcher process that hands it to the build
and exits at once, so that the build is nobody's child: its CPU time is its own (written
with its progress to ``mlncla-kernels.json`` beside the lock), not added to the query's
process when that one exits, and a long-lived process (the service) keeps no zombie.
numba writes each cache file to a temporary name and renames it, so a reader never sees a
half-written file; the lock keeps two processes from writing the same index at once (its
entries would then be numbered alike), and the kernels load nothing from a cache that is
being built (:mod:`mlncla.inference.kernels`).

A process that waits for the build reports the status's progress to the callbacks
registered with :func:`watching_build` (the CLI's progress bar): this module imports nothing
heavy, so that a command can register one before it knows whether it will sample.
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

__all__ = [
    "LOCK_NAME",
    "STATUS_NAME",
    "build_kernels",
    "build_running",
    "cache_directory",
    "holding_build_lock",
    "main",
    "read_status",
    "report_progress",
    "start_build",
    "watching_build",
]

LOCK_NAME = "mlncla-kernels.lock"
STATUS_NAME = "mlncla-kernels.json"

_MODEL = """person = {A, B, C}
colour = {Red, Green}
Smokes(person)
Cancer(person)
Friends(person, person)
Likes(person, colour!)
1.5 Smokes(x) => Cancer(x)
1.1 Friends(x, y) => (Smokes(x) <=> Smokes(y))
-0.5 Likes(x, Red) ^ Smokes(x)
Cancer(x) => Smokes(x).
"""
_EVIDENCE = "Friends(A, B)\nFriends(B, C)\n"


@functools.lru_cache(maxsize=1)
def cache_directory() -> Path | None:
    """Where numba caches the kernels (``None`` if it cannot cache them)."""
    from mlncla.inference.state import recount

    try:
        locator = recount._cache._impl.locator  # type: ignore[attr-defined]
    except AttributeError:  # numba's null cache: nothing is saved
        return None
    locator.ensure_cache_path()
    return Path(locator.get_cache_path())


def _try_lock(handle: IO[str], blocking: bool) -> bool:
    try:
        import fcntl
    except ImportError:  # no advisory locks here: builds may overlap (each write is atomic)
        return True
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
    except BlockingIOError:
        return False
    return True


def build_running(directory: Path | None) -> bool:
    """Whether some process holds the build lock of the cache in ``directory``."""
    if directory is None:
        return False
    with open(directory / LOCK_NAME, "a") as handle:
        return not _try_lock(handle, blocking=False)  # closing releases it


@contextlib.contextmanager
def holding_build_lock(directory: Path | None, *, wait: bool = True) -> Iterator[bool]:
    """Hold the build lock of ``directory`` (waiting for it, unless ``wait`` is false);
    yields whether it is held."""
    if directory is None:
        yield True
        return
    with open(directory / LOCK_NAME, "a") as handle:
        yield _try_lock(handle, blocking=wait)


_LAUNCHER = """
import subprocess, sys
lock = open(sys.argv[1], "a")
try:
    import fcntl
except ImportError:
    pass
else:
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        sys.exit(0)  # a build is under way
quiet = subprocess.DEVNULL
subprocess.Popen(
    [sys.executable, "-m", "mlncla.inference.kernel_build", "--locked", str(lock.fileno())],
    pass_fds=(lock.fileno(),), start_new_session=True, stdin=quiet, stdout=quiet, stderr=quiet,
)
"""


def start_build(directory: Path | None) -> None:
    """Start a build in the background unless one is under way (returns once the build,
    if started, holds the lock)."""
    if directory is None:
        return
    import subprocess  # here, not above: the CLI imports this module on every query

    subprocess.run(
        [sys.executable, "-S", "-c", _LAUNCHER, str(directory / LOCK_NAME)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        check=False,
        timeout=60,
    )


def read_status(directory: Path | None) -> dict[str, Any] | None:
    """The build's status (``steps_done``, ``steps``, ``cpu_s``...), or None if there is
    none yet or it cannot be read."""
    if directory is None:
        return None
    try:
        status = json.loads((directory / STATUS_NAME).read_text())
    except (OSError, ValueError):  # not written yet, or from a build of another version
        return None
    return status if isinstance(status, dict) else None


_watchers: list[Callable[[int, int], None]] = []


@contextlib.contextmanager
def watching_build(watcher: Callable[[int, int], None]) -> Iterator[None]:
    """While in the block, a wait for the build calls ``watcher(steps done, steps)`` with
    the build's progress (from its status file) at every poll."""
    _watchers.append(watcher)
    try:
        yield
    finally:
        _watchers.remove(watcher)


def report_progress(directory: Path | None) -> None:
    """Tell the watchers how far the build is (nothing if it has not said yet)."""
    if not _watchers:
        return
    status = read_status(directory)
    if status is None or not isinstance(status.get("steps"), int):
        return
    done = status.get("steps_done", 0)
    for watcher in list(_watchers):
        watcher(done if isinstance(done, int) else 0, status["steps"])


def _write_status(directory: Path | None, status: dict[str, Any]) -> None:
    if directory is None:
        return
    path = directory / STATUS_NAME
    temporary = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    temporary.write_text(json.dumps(status, indent=2) + "\n")
    os.replace(temporary, path)


def _steps() -> list[tuple[str, Callable[[], object]]]:
    import numpy as np

    from mlncla.grounding import find_components, ground
    from mlncla.inference.algorithms import SamplerOptions
    from mlncla.inference.samplers import gibbs, maxwalksat_map, mcsat
    from mlncla.inference.subnetwork import select_components
    from mlncla.inference.tempering import tempered_gibbs, tempered_mcsat
    from mlncla.model import Evidence
    from mlncla.syntax import parse_database, parse_mln

    mln = parse_mln(_MODEL)
    evidence = Evidence.from_databases(
        mln.signature, [parse_database(_EVIDENCE)], query=["Smokes", "Cancer", "Likes"]
    )
    network = ground(mln, evidence)
    components = find_components(network)
    local = select_components(network, components, np.arange(components.count), network.mln.weights)
    few = SamplerOptions(samples=4, burn_in=2, seed=0, chains=2)
    no_sweep = SamplerOptions(samples=4, burn_in=2, seed=0, gibbs_sweep=False, start_map=True)
    return [
        ("MC-SAT", lambda: mcsat(local, few)),
        ("MC-SAT without the Gibbs sweep, from MaxWalkSAT", lambda: mcsat(local, no_sweep)),
        ("Gibbs", lambda: gibbs(local, few)),
        ("MaxWalkSAT", lambda: maxwalksat_map(local, few)),
        ("tempered Gibbs", lambda: tempered_gibbs(local, few)),
        ("tempered MC-SAT", lambda: tempered_mcsat(local, few)),
    ]


def build_kernels(progress: Callable[[int, int], None] | None = None) -> None:
    """Compile the kernels for the types every driver passes, into numba's cache.

    Parameters
    ----------
    progress : callable or None
        Called with (steps done, steps) after each driver.
    """
    os.environ["MLNCLA_KERNELS"] = "compile"
    steps = _steps()
    if progress is not None:
        progress(0, len(steps))
    for done, (_name, run) in enumerate(steps, start=1):
        run()
        if progress is not None:
            progress(done, len(steps))


def main(arguments: list[str] | None = None) -> int:
    """Build the cache unless another process is building it; 0 either way.

    ``--locked FD``: the lock is held already, on the open file ``FD`` (from
    :func:`start_build`'s launcher).
    """
    arguments = sys.argv[1:] if arguments is None else arguments
    directory = cache_directory()
    if arguments[:1] == ["--locked"]:
        locked = os.fdopen(int(arguments[1]), "a")
        with locked:
            _build(directory)
        return 0
    with holding_build_lock(directory, wait=False) as held:
        if held:
            _build(directory)
    return 0


def _build(directory: Path | None) -> None:
    started = time.time()
    status: dict[str, Any] = {"pid": os.getpid(), "started": started, "steps_done": 0}

    def progress(done: int, total: int) -> None:
        status.update(steps_done=done, steps=total, cpu_s=time.process_time())
        _write_status(directory, status)

    _write_status(directory, status)
    try:
        build_kernels(progress)
    except Exception as error:  # nobody sees the build's stderr: say it in the status
        status.update(error=f"{type(error).__name__}: {error}", cpu_s=time.process_time())
        _write_status(directory, status)
        raise
    status.update(finished=time.time(), wall_s=time.time() - started)
    _write_status(directory, status)


if __name__ == "__main__":
    raise SystemExit(main())
