"""Loading ``.mln`` files, with the grammar imported only when a file must be parsed by it.

A model read again and again (``mlncla infer`` on a learned model) comes from the model
cache (:mod:`mlncla.syntax.model_cache`). A miss is read by the plain-line reader
(:mod:`mlncla.syntax.fast_mln`) when every line is one it reads -- as in a learned model,
one formula per line -- and otherwise by the parser (:mod:`mlncla.syntax.mln_parser`,
lark and its grammar), which costs more start-up than the cached model's whole load. A
text that the plain reader reads but that does not build into a model (an undeclared
predicate, a type conflict...) is parsed again by the grammar's path, which reports it:
errors are the same whichever reader saw the text first.
"""

from __future__ import annotations

from pathlib import Path

from mlncla.errors import MlnclaError
from mlncla.model.mln import MLN
from mlncla.model.signature import Signature
from mlncla.syntax.model_cache import (
    cached_only,
    collector_paused,
    is_cached,
    model_cache_dir,
    store_model,
)
from mlncla.syntax.printer import format_mln
from mlncla.syntax.source import SourceText, read_source

__all__ = ["load_mln", "parse_mln", "parse_plain", "save_mln"]


def parse_plain(source: SourceText, signature: Signature | None = None) -> MLN | None:
    """The model of ``source`` if the plain-line reader reads all of it and it builds
    without error; None otherwise (the grammar's path then parses it, and reports)."""
    # Imported here: a process that finds its model in the cache needs neither.
    from mlncla.syntax.fast_mln import read_plain_statements
    from mlncla.syntax.mln_builder import ModelBuilder

    with collector_paused():  # tens of thousands of objects, none of them garbage
        statements = read_plain_statements(source)
        if statements is None:
            return None
        builder = ModelBuilder(lambda _: statements, signature=signature or Signature())
        try:
            builder.run(source, None)
            return MLN.from_templates(builder.signature, builder.templates)
        except MlnclaError:
            return None


def parse_mln(
    text: str,
    *,
    path: str = "<string>",
    directory: str | Path | None = None,
    signature: Signature | None = None,
) -> MLN:
    """Parse Alchemy ``.mln`` text (as :func:`mlncla.syntax.mln_parser.parse_mln`, whose
    grammar reads what the plain-line reader does not).

    Raises
    ------
    MlnSyntaxError, UnsupportedSyntaxError, IncludeError, SemanticError
        With file:line:col, the line and a caret.

    Examples
    --------
    >>> mln = parse_mln("person = {Anna, Bob}\\nSmokes(person)\\n1.5 Smokes(x)")
    >>> len(mln), mln.weights.tolist()
    (1, [1.5])
    """
    found = parse_plain(SourceText(text, path), signature)
    if found is not None:
        return found
    from mlncla.syntax.mln_parser import parse_mln as parse_with_grammar

    return parse_with_grammar(text, path=path, directory=directory, signature=signature)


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
    try:
        source: SourceText | None = read_source(path)
    except MlnclaError:
        source = None  # the parser reads the file again and reports the problem
    if source is not None:
        try:
            found = None if signature is not None else cached_only(Path(path), source.text)
            if found is None:
                found = parse_plain(source, signature)
                if found is not None and signature is None:
                    store_model(Path(path), source.text, found)
        except (OSError, RuntimeError):  # a path that does not resolve: the parser says
            found = None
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
