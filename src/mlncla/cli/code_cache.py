"""The methods that ``dataclasses`` writes, compiled once and kept, as Python keeps bytecode.

``@dataclass`` writes each class's ``__init__``, ``__repr__``, ``__eq__``, ``__hash__``
(and, for a frozen class, ``__setattr__`` and ``__delattr__``) as source text and
compiles it with ``exec`` when the class is created: for the 53 dataclasses that
``mlncla infer`` imports, 170 million instructions, a sixth of the whole process on a
cached model, spent parsing and compiling the same few hundred short texts in every
process. While the command's modules are imported, :func:`kept_dataclass_code` lets
``dataclasses`` run, unchanged, code objects compiled from the same texts by the same
Python in an earlier process, kept in the user's cache (:mod:`mlncla.user_cache`) under a
name that carries the interpreter's cache tag and bytecode magic number; a text not seen
before is compiled as ``dataclasses`` would compile it (``compile`` with no inherited
``__future__`` flags, like its ``exec``), and the file is rewritten. The classes are the
same either way: same texts, same compiler, same code. Only the command line does this
(its ``main`` entered as the process's command), not the library.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib.util
import logging
import marshal
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from types import CodeType
from typing import Any

from mlncla.user_cache import user_cache_dir

__all__ = ["kept_dataclass_code"]

log = logging.getLogger(__name__)

MAX_ENTRIES = 4096  # beyond this, a rewrite keeps only the texts of the process writing


class _Codes:
    """Texts -> code objects: those read from ``path``, and those this process used."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.read: dict[str, CodeType] = {}
        self.used: dict[str, CodeType] = {}
        self.compiled = 0
        with contextlib.suppress(OSError):
            data = path.read_bytes()  # (marshal.load on a file reads it piece by piece)
            try:
                found = marshal.loads(data)
            except (EOFError, ValueError, TypeError) as error:  # written otherwise
                log.debug("ignoring the kept code %s: %s", path, error)
                found = None
            if isinstance(found, dict) and all(
                isinstance(k, str) and isinstance(v, CodeType) for k, v in found.items()
            ):
                self.read = found

    def exec(self, source: Any, globals: Any = None, locals: Any = None) -> None:
        """``exec`` for the dataclasses module: its source texts from the kept code."""
        if isinstance(source, str):
            code = self.read.get(source)
            if code is None:
                # as dataclasses' own exec compiles it: its module has no __future__ imports
                code = compile(source, "<string>", "exec", dont_inherit=True)
                self.compiled += 1
            self.used[source] = code
            source = code
        exec(source, globals, locals)  # the text dataclasses wrote, or its code

    def save(self) -> None:
        """Rewrite the file with the texts used here (and the others kept, up to a bound)."""
        if not self.compiled:
            return
        kept = {**self.read, **self.used} if len(self.read) < MAX_ENTRIES else dict(self.used)
        temporary = self.path.with_name(f"{self.path.name}.{os.getpid()}.tmp")
        try:
            descriptor = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
            with open(descriptor, "wb") as handle:
                marshal.dump(kept, handle)
            os.replace(temporary, self.path)  # readers see the whole file or the old one
        except OSError as error:  # a full or read-only cache only costs the next compile
            log.debug("dataclass code not kept: %s", error)
            with contextlib.suppress(OSError):
                temporary.unlink()


@contextlib.contextmanager
def kept_dataclass_code() -> Iterator[None]:
    """Dataclasses created in the block run kept code objects for their generated methods
    (see the module's docstring); nothing changes if there is no usable cache directory,
    or ``dataclasses`` already has an ``exec`` of its own.

    >>> from dataclasses import dataclass
    >>> with kept_dataclass_code():
    ...     @dataclass(frozen=True)
    ...     class Point:
    ...         x: int
    >>> Point(3)
    Point(x=3)
    """
    folder = user_cache_dir("code")
    if folder is None or "exec" in vars(dataclasses):
        yield
        return
    tag = f"{sys.implementation.cache_tag}-{importlib.util.MAGIC_NUMBER.hex()}"
    codes = _Codes(folder / f"dataclasses-{tag}.marshal")
    dataclasses.exec = codes.exec  # type: ignore[attr-defined]  # found before the builtin
    try:
        yield
    finally:
        del dataclasses.exec  # type: ignore[attr-defined]
        codes.save()
