"""Where numba caches the compiled kernels when it cannot use its own places.

The kernels are compiled with ``cache=True``. numba stores the cache next to the source
(``__pycache__``) or, if that is not writable, in the user's cache directory; when neither
works -- a read-only install run by a user without a writable home, as a service account
-- it raises "cannot cache function ...: no locator available". This module runs once,
first thing when the inference package is imported (the one import-time side effect of
the package, and only in that case): it asks numba's own locators whether they would
succeed for a function of this package, and if not, and the user has not chosen a
directory with ``NUMBA_CACHE_DIR``, points numba at the first usable of
``$XDG_CACHE_HOME/mlncla/numba``, ``~/.cache/mlncla/numba`` and a private
``$TMPDIR/mlncla-numba-<uid>`` (created 0700 and used only if owned by this user, since
numba loads pickled code from it).
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import MutableMapping
from pathlib import Path

__all__ = ["configure_numba_cache"]


def _probe() -> None:
    """A function of this package, for numba's locators to inspect."""


def _numba_can_cache() -> bool:
    from numba.core import caching

    source = Path(__file__)
    for locator in (caching.InTreeCacheLocator, caching.UserWideCacheLocator):
        if locator.from_function(_probe, str(source)) is not None:
            return True
    return False


def _usable(directory: Path) -> bool:
    try:
        directory.mkdir(mode=0o700, parents=True, exist_ok=True)
        info = directory.stat()
        if hasattr(os, "getuid") and info.st_uid != os.getuid():
            return False
        if info.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
            return False
        with tempfile.TemporaryFile(dir=directory):
            pass
    except OSError:
        return False
    return True


def _candidates(environ: MutableMapping[str, str]) -> list[Path]:
    found = []
    if environ.get("XDG_CACHE_HOME"):
        found.append(Path(environ["XDG_CACHE_HOME"]) / "mlncla" / "numba")
    with contextlib.suppress(RuntimeError):  # no home directory at all
        found.append(Path.home() / ".cache" / "mlncla" / "numba")
    user = os.getuid() if hasattr(os, "getuid") else os.getpid()
    found.append(Path(tempfile.gettempdir()) / f"mlncla-numba-{user}")
    return found


def configure_numba_cache(environ: MutableMapping[str, str] | None = None) -> Path | None:
    """Give numba a writable cache directory if it has none; returns the one chosen.

    Returns ``None`` (and changes nothing) if ``NUMBA_CACHE_DIR`` is set, if numba can
    cache on its own, or if no candidate directory is usable (numba then reports it).
    """
    environ = os.environ if environ is None else environ
    if environ.get("NUMBA_CACHE_DIR") or _numba_can_cache():
        return None
    for directory in _candidates(environ):
        if _usable(directory):
            from numba.core import config

            environ["NUMBA_CACHE_DIR"] = str(directory)
            # numba has read its configuration already (the probe imported it)
            config.CACHE_DIR = str(directory)
            return directory
    return None
