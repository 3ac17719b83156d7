"""``#include "file.mln"``: finding the file, refusing what cannot be one, reading it.

Every failure is an :class:`IncludeError` at the ``#include`` line, also those the operating
system would only report without a position (a NUL in the name: "embedded null byte"; a
name component over 255 bytes: "File name too long").
"""

from __future__ import annotations

from pathlib import Path

from mlncla.errors import IncludeError, InputFileError
from mlncla.syntax.mln_statements import IncludeStatement
from mlncla.syntax.source import SourceText, read_source

__all__ = ["MAX_INCLUDE_DEPTH", "MAX_NAME_BYTES", "include_target", "read_included"]

MAX_INCLUDE_DEPTH = 100  # files open at once through #include
# Longest file-name component the common file systems take (ext4, APFS, NTFS), in bytes.
MAX_NAME_BYTES = 255


def _check_name(statement: IncludeStatement) -> None:
    if "\0" in statement.path:
        raise IncludeError(
            f"#include {statement.path!r}: the file name contains a NUL character",
            span=statement.span,
            hint="file names cannot contain NUL; write the name of an existing .mln file",
        )
    for part in Path(statement.path).parts:
        size = len(part.encode("utf-8", "surrogatepass"))
        if size > MAX_NAME_BYTES:
            shown = statement.path if len(statement.path) <= 60 else statement.path[:57] + "..."
            raise IncludeError(
                f'#include "{shown}": the file name has a component of {size} bytes, more '
                f"than the {MAX_NAME_BYTES} a file system allows",
                span=statement.span,
                hint="shorten the file (or folder) name",
            )


def include_target(
    statement: IncludeStatement, directory: Path | None, including: list[Path]
) -> tuple[Path, Path]:
    """The included file as written (for messages) and resolved (to spot cycles against
    ``including``, the files open around it).

    Raises
    ------
    IncludeError
        A name no file can have, a missing file, a cycle, or too deep a chain.
    """
    _check_name(statement)
    target = Path(statement.path)
    if not target.is_absolute():
        target = (directory or Path.cwd()) / target
    try:
        resolved = target.resolve()
    except (RuntimeError, OSError) as exc:  # a symlink loop (RuntimeError before 3.13)
        raise IncludeError(
            f'#include "{statement.path}": cannot resolve {target} ({exc})',
            span=statement.span,
            hint="the path is a loop of symbolic links; point it at a real file",
        ) from None
    if len(including) >= MAX_INCLUDE_DEPTH:
        raise IncludeError(
            f'#include "{statement.path}": more than {MAX_INCLUDE_DEPTH} files '
            "included inside each other",
            span=statement.span,
            hint="flatten the chain of #include files",
        )
    if resolved in including:
        chain = " -> ".join(p.name for p in (*including, resolved))
        raise IncludeError(
            f"#include cycle: {chain}",
            span=statement.span,
            hint="remove one of the #include lines",
        )
    try:
        is_file = resolved.is_file()
    except OSError as exc:  # the OS refuses the whole path (longer than PATH_MAX)
        raise IncludeError(
            f'#include "{statement.path}": cannot open {target} ({exc.strerror})',
            span=statement.span,
            hint="shorten the path",
        ) from None
    if not is_file:
        raise IncludeError(
            f'#include "{statement.path}": no such file ({target})',
            span=statement.span,
            hint="paths are relative to the including file",
        )
    return target, resolved


def read_included(statement: IncludeStatement, target: Path) -> SourceText:
    """The included file's text; a failure to read it is positioned at the ``#include``.

    Raises
    ------
    IncludeError
    """
    try:
        return read_source(target)
    except InputFileError as error:
        raise IncludeError(
            f'#include "{statement.path}": {error.message}', span=statement.span, hint=error.hint
        ) from None
