"""Parsed model files kept on disk, as Python keeps bytecode.

A learned model is 1,414 formulas on as many lines; parsing them costs a fraction of a
second in every process that reads the file (a robot calling ``mlncla infer`` again and
again on one model). The parsed :class:`~mlncla.model.MLN` is pickled in the user's cache
(:mod:`mlncla.user_cache`), under a key made of the mlncla version, the grammar, the
file's resolved path and its text: any change to one of them is a miss, and the file is
parsed again. Only self-contained files are kept (no ``#include``, no signature given by
the caller), and only models that parsed without error. Set ``MLNCLA_MODEL_CACHE=0`` to
turn it off. A cache entry that cannot be read is ignored (and replaced).
"""

from __future__ import annotations

import contextlib
import gc
import hashlib
import logging
import os
import pickle
from collections.abc import Callable, Iterator
from functools import cache
from pathlib import Path

from mlncla.model.mln import MLN
from mlncla.user_cache import user_cache_dir
from mlncla.version import __version__

__all__ = [
    "cached_model",
    "cached_only",
    "collector_paused",
    "grammar_cache",
    "is_cached",
    "model_cache_dir",
    "store_model",
]

log = logging.getLogger(__name__)

MAX_ENTRIES = 64  # the oldest entries beyond this are removed when one is written


@cache
def _grammar_digest() -> str:
    """The version, and the grammars and code that turn text into a model: a change to
    any of them makes every cached model a miss. (The folders are read as files, not
    through ``importlib.resources``, whose import and zip support cost more than the
    reading.)"""
    digest = hashlib.sha256(__version__.encode())
    syntax = Path(__file__).parent
    for folder, suffix in (
        (syntax / "grammar", ".lark"),
        (syntax, ".py"),
        (syntax.parent / "model", ".py"),
        (syntax.parent / "logic", ".py"),
    ):
        for item in sorted(folder.iterdir(), key=lambda p: p.name):
            if item.name.endswith(suffix):
                digest.update(item.name.encode())
                digest.update(item.read_bytes())
    return digest.hexdigest()


def grammar_cache(name: str) -> str | bool:
    """Lark's ``cache`` option for grammar ``name``: a file in the user's cache (lark
    checks its hash of the grammar before using it), or False if there is no such place.
    (Lark's own default is a predictably named file in the shared temporary directory.)"""
    folder = user_cache_dir("grammars")
    if folder is None:
        return False
    return str(folder / f"{name}-{_grammar_digest()[:16]}.lark-cache")


def model_cache_dir() -> Path | None:
    """Where parsed models are kept; None if turned off or no directory is usable."""
    if os.environ.get("MLNCLA_MODEL_CACHE", "1") == "0":
        return None
    return user_cache_dir("models")


def _entry(path: Path, text: str) -> Path | None:
    """The cache file of this path and text; None if the file is not cached at all."""
    folder = model_cache_dir()
    if folder is None or "#include" in text:
        return None
    key = hashlib.sha256()
    for part in (_grammar_digest(), str(path.resolve()), text):
        key.update(part.encode("utf-8", "surrogatepass"))
        key.update(b"\0")
    return folder / f"{key.hexdigest()}.pickle"


@contextlib.contextmanager
def collector_paused() -> Iterator[None]:
    """Pause Python's cyclic garbage collector while a model's objects are made.

    A model is tens of thousands of small objects, none of them garbage: every 700 of
    them the collector runs, and every tenth run scans what the earlier ones kept (a
    fifth of the time of unpickling a learned model, measured in a process that holds
    little else). Reference counting still frees
    what is dropped meanwhile; the collector runs again, as before, afterwards (unless
    it was off to begin with).
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _load(entry: Path) -> MLN | None:
    if entry.is_file():
        try:
            with entry.open("rb") as handle, collector_paused():
                found = pickle.load(handle)
            if isinstance(found, MLN):
                return found
        except Exception as error:  # any unreadable entry is a miss
            log.debug("ignoring the cached model %s: %s", entry, error)
    return None


def cached_only(path: Path, text: str) -> MLN | None:
    """The MLN kept for this path and text, or None (without parsing: the caller need
    not load the parser for a hit)."""
    entry = _entry(path, text)
    return None if entry is None else _load(entry)


def is_cached(path: Path, text: str) -> bool:
    """Whether an entry is kept for this path and text (not whether it can be read)."""
    entry = _entry(path, text)
    return entry is not None and entry.is_file()


def store_model(path: Path, text: str, mln: MLN) -> None:
    """Keep ``mln`` as the parse of this path and text (nothing if caching is off)."""
    entry = _entry(path, text)
    if entry is not None:
        _store(entry.parent, entry, mln)


def cached_model(path: Path, text: str, parse: Callable[[], MLN]) -> MLN:
    """``parse()``, or the MLN it gave last time for this path and text."""
    entry = _entry(path, text)
    if entry is None:
        return parse()
    found = _load(entry)
    if found is not None:
        return found
    mln = parse()  # (a parse error propagates: nothing is stored)
    _store(entry.parent, entry, mln)
    return mln


def _store(folder: Path, entry: Path, mln: MLN) -> None:
    import tempfile  # here: a process that only reads the cache loads neither

    from mlncla.syntax.model_pickle import dump_model

    temporary: Path | None = None
    # Found now, so that the entry keeps them: each reader would walk the formulas again.
    _ = mln.plus_variables, mln.skeleton_shapes
    try:
        with tempfile.NamedTemporaryFile(dir=folder, suffix=".tmp", delete=False) as handle:
            temporary = Path(handle.name)
            dump_model(mln, handle)
        os.replace(temporary, entry)  # readers see the whole entry or none
        entries = sorted(folder.glob("*.pickle"), key=lambda p: p.stat().st_mtime)
        for old in entries[:-MAX_ENTRIES]:
            old.unlink(missing_ok=True)
    except OSError as error:  # a full or read-only cache only costs the next parse
        log.debug("parsed model not cached: %s", error)
        if temporary is not None:
            with contextlib.suppress(OSError):
                temporary.unlink(missing_ok=True)
