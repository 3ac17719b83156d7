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
from mlncla.syntax.model_cache import cached_only, is_cached, model_cache_dir
from mlncla.syntax.printer import format_mln
from mlncla.syntax.source import read_source

__all__ = ["load_mln", "save_mln"]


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


def save_mln(mln: MLN, path: str | Path) -> None:
    """Write ``mln`` with one formula per line (``+`` templates expanded, as Alchemy's
    ``learnwts`` writes them), and keep its parse in the model cache: the first
    :func:`load_mln` of the file is then as fast as the later ones (the parser is
    imported only if the text is not in the cache already).

    Raises
    ------
    OSError
        The file cannot be written.
    """
    text = format_mln(mln, expand=True)
    Path(path).write_text(text)
    if model_cache_dir() is not None and not is_cached(Path(path), text):
        load_mln(path)
