"""Syntax layer: Alchemy ``.mln``/``.db`` text <-> model objects (lark grammars, printer).

``parse_mln`` is imported on first use, and ``load_mln`` and ``save_mln`` import the
parser only for a text not in the model cache: lark is not loaded by a process that reads
only cached models and plain evidence.
"""

from typing import TYPE_CHECKING, Any

from mlncla.syntax.db_parser import load_database, load_evidence, parse_database
from mlncla.syntax.model_files import load_mln, save_mln
from mlncla.syntax.printer import (
    format_database,
    format_formula,
    format_literal,
    format_mln,
    format_term,
)
from mlncla.syntax.runtime_evidence import database_from_atoms, database_from_dict

if TYPE_CHECKING:
    from mlncla.syntax.mln_parser import parse_mln


def __getattr__(name: str) -> Any:
    if name == "parse_mln":
        from mlncla.syntax.mln_parser import parse_mln

        return parse_mln
    raise AttributeError(f"module 'mlncla.syntax' has no attribute {name!r}")


__all__ = [
    "database_from_atoms",
    "database_from_dict",
    "format_database",
    "format_formula",
    "format_literal",
    "format_mln",
    "format_term",
    "load_database",
    "load_evidence",
    "load_mln",
    "parse_database",
    "parse_mln",
    "save_mln",
]
