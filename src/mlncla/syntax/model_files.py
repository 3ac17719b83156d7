"""Loading ``.mln`` files, with the grammar imported only when a file must be parsed.

A model read again and again (``mlncla infer`` on a learned model) comes from the model
cache (:mod:`mlncla.syntax.model_cache`); only a miss imports the parser
(:mod:`mlncla.syntax.mln_parser`, lark and its grammar), which costs more start-up than
the cached model's whole load.
"""

from __future__ import annotations

from pathlib import Path

from mlncla.errors import MlnclaError
from mlncla.model.mln import MLN
from mlncla.model.signature import Signature
from mlncla.syntax.model_cache import cached_only
from mlncla.syntax.source import read_source

__all__ = ["load_mln"]


def load_mln(path: str | Path, *, signature: Signature | None = None) -> MLN:
    """Read and parse a ``.mln`` file (``#include`` paths are relative to it); see
    :func:`~mlncla.syntax.parse_mln` for ``signature``.

    Raises
    ------
    InputFileError
        The file cannot be read.
    MlnSyntaxError, UnsupportedSyntaxError, IncludeError, SemanticError
        As :func:`~mlncla.syntax.parse_mln`.
    """
    if signature is None:
        try:
            found = cached_only(Path(path), read_source(path).text)
        except (MlnclaError, OSError, RuntimeError):
            found = None  # the parser reads the file again and reports the problem
        if found is not None:
            return found
    from mlncla.syntax.mln_parser import load_mln as parse_file

    return parse_file(path, signature=signature)
