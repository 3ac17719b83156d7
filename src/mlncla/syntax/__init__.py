"""Syntax layer: Alchemy ``.mln``/``.db`` text <-> model objects (lark grammars, printer).

``parse_mln``, ``load_mln`` and ``save_mln`` import the parser only for a text that is
neither in the model cache nor plain lines (one formula per line), and the evidence
readers only for lines that are not plain ground atoms: lark is not loaded by a process
that reads learned models and plain evidence.
"""

from mlncla.syntax.db_parser import load_database, load_evidence, parse_database
from mlncla.syntax.model_files import load_mln, parse_mln, save_mln
from mlncla.syntax.printer import (
    format_database,
    format_formula,
    format_literal,
    format_mln,
    format_term,
)
from mlncla.syntax.runtime_evidence import database_from_atoms, database_from_dict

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
