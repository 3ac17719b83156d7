"""The per-user cache directory (compiled kernels, parsed models).

The first usable of ``$XDG_CACHE_HOME/mlncla/<name>``, ``~/.cache/mlncla/<name>`` and a
private ``$TMPDIR/mlncla-<name>-<uid>``: created 0700, and used only if this user owns it
and no one else may write to it, since what is cached there is loaded as code (numba's
kernels) or unpickled (parsed models).
"""

from __future__ import annotations

import contextlib
import os
import stat
from collections.abc import Iterator, Mapping
from pathlib import Path

__all__ = ["cache_candidates", "usable_cache_dir", "user_cache_dir"]


def usable_cache_dir(directory: Path) -> bool:
    """Can ``directory`` be created (0700), written, and trusted (ours alone)?"""
    try:
        directory.mkdir(mode=0o700, parents=True, exist_ok=True)
        info = directory.stat()
        if hasattr(os, "getuid") and info.st_uid != os.getuid():
            return False
        if info.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
            return False
        # A file created and removed, as tempfile.TemporaryFile would (whose import,
        # with shutil's and random's, costs more than the whole cached-model load).
        probe = directory / f".probe-{os.urandom(8).hex()}"
        os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
        probe.unlink()
    except OSError:
        return False
    return True


def _candidates(name: str, environ: Mapping[str, str] | None) -> Iterator[Path]:
    environ = os.environ if environ is None else environ
    if environ.get("XDG_CACHE_HOME"):
        yield Path(environ["XDG_CACHE_HOME"]) / "mlncla" / name
    home = None
    with contextlib.suppress(RuntimeError):  # no home directory at all
        home = Path.home()
    if home is not None:
        yield home / ".cache" / "mlncla" / name
    import tempfile  # only when the user's own places are not usable

    user = os.getuid() if hasattr(os, "getuid") else os.getpid()
    yield Path(tempfile.gettempdir()) / f"mlncla-{name}-{user}"


def cache_candidates(name: str, environ: Mapping[str, str] | None = None) -> list[Path]:
    """The cache directories tried for ``name``, in order of preference, usable or not.

    Parameters
    ----------
    name : str
        The cache's name (``"numba"``, ``"models"``): the last path component.
    environ : Mapping or None
        The environment to read ``XDG_CACHE_HOME`` from (``os.environ`` if None).

    Returns
    -------
    list of Path
        ``$XDG_CACHE_HOME/mlncla/<name>`` (if set), ``~/.cache/mlncla/<name>`` (if there is a
        home directory) and ``$TMPDIR/mlncla-<name>-<uid>``.

    Examples
    --------
    >>> str(cache_candidates("models", {"XDG_CACHE_HOME": "/srv/cache"})[0])
    '/srv/cache/mlncla/models'
    """
    return list(_candidates(name, environ))


def user_cache_dir(name: str, environ: Mapping[str, str] | None = None) -> Path | None:
    """The first usable cache directory for ``name``, or None if there is none."""
    for directory in _candidates(name, environ):
        if usable_cache_dir(directory):
            return directory
    return None
