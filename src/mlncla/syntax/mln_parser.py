"""Parsing ``.mln`` text into an :class:`~mlncla.model.MLN` with the grammar (lark).

The grammar reads every statement of the dialect; what the statements mean (Alchemy's
rules) is :mod:`mlncla.syntax.mln_builder`'s. ``[formula]`` (indivisible) means the same
as ``formula``: mlncla never splits a formula's weight. ``#include`` is followed
iteratively (up to :data:`MAX_INCLUDE_DEPTH` files deep). Files of one plain formula per
line are read without the grammar (:mod:`mlncla.syntax.fast_mln`); this parser is that
reader's reference, and reads everything else.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedInput, VisitError

from mlncla.errors import IncludeError, MlnclaError, MlnSyntaxError
from mlncla.model.mln import MLN
from mlncla.model.signature import Signature
from mlncla.syntax.includes import MAX_INCLUDE_DEPTH
from mlncla.syntax.lexing import LineContinuation
from mlncla.syntax.mln_builder import ModelBuilder
from mlncla.syntax.mln_transformer import MlnTransformer
from mlncla.syntax.model_cache import cached_model, grammar_cache
from mlncla.syntax.source import SourceText, read_source, syntax_error

__all__ = ["MAX_INCLUDE_DEPTH", "load_mln", "parse_mln"]


@lru_cache(maxsize=1)
def _parser() -> Lark:
    return Lark.open_from_package(
        "mlncla.syntax",
        "grammar/mln.lark",
        parser="lalr",
        lexer="contextual",
        postlex=LineContinuation(),
        maybe_placeholders=True,
        cache=grammar_cache("mln"),  # the analysed grammar: 80 ms less per process
    )


def _statements(source: SourceText) -> list[object]:
    try:
        tree = _parser().parse(source.text)
    except UnexpectedInput as exc:
        raise syntax_error(source, exc) from None
    transformer = MlnTransformer(source)
    statements: list[object] = []
    # One statement at a time, so a formula nested too deeply for the (recursive) tree
    # transformation is reported at its own line.
    for child in tree.children:
        try:
            statements.append(transformer.transform(child) if isinstance(child, Tree) else child)
        except VisitError as exc:
            if isinstance(exc.orig_exc, MlnclaError):
                raise exc.orig_exc from None
            raise
        except RecursionError:
            raise _too_deep(source, child) from None
    return statements


def _too_deep(source: SourceText, statement: object) -> MlnSyntaxError:
    token = None
    stack = [statement]
    while stack and token is None:  # the statement's first token, depth first
        node = stack.pop()
        if isinstance(node, Token):
            token = node
        elif isinstance(node, Tree):
            stack.extend(reversed(node.children))
    return MlnSyntaxError(
        "this formula is nested too deeply to read (hundreds of levels of connectives, "
        "parentheses or quantifiers)",
        span=source.token_span(token) if token is not None else source.span(1, 1),
        hint="split the formula into several, or remove redundant parentheses and negations",
    )


def parse_mln(
    text: str,
    *,
    path: str = "<string>",
    directory: str | Path | None = None,
    signature: Signature | None = None,
) -> MLN:
    """Parse Alchemy ``.mln`` text.

    Parameters
    ----------
    text
        The model.
    path
        Name shown in error messages.
    directory
        Where relative ``#include`` paths start (default: the current directory).
    signature
        Declarations already in force (e.g. a knowledge base's), so the text may use
        their predicates and domains without declaring them again.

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
    builder = ModelBuilder(_statements, signature=signature or Signature())
    builder.run(SourceText(text, path), Path(directory) if directory is not None else None)
    return MLN.from_templates(builder.signature, builder.templates)


def load_mln(path: str | Path, *, signature: Signature | None = None) -> MLN:
    """Read and parse a ``.mln`` file (``#include`` paths are relative to it); see
    :func:`parse_mln` for ``signature``.

    Raises
    ------
    InputFileError
        The file cannot be read.
    MlnSyntaxError, UnsupportedSyntaxError, IncludeError, SemanticError
        As :func:`parse_mln`.
    """
    source = read_source(path)
    try:
        resolved = Path(path).resolve()
    except RuntimeError as exc:  # a symlink loop (Python < 3.13)
        raise IncludeError(f"cannot resolve {path}: {exc}") from None

    def parse() -> MLN:
        builder = ModelBuilder(
            _statements, signature=signature or Signature(), including=[resolved]
        )
        builder.run(source, resolved.parent)
        return MLN.from_templates(builder.signature, builder.templates)

    if signature is not None:
        return parse()
    return cached_model(resolved, source.text, parse)
