"""mlncla: Markov logic networks with cumulative learning (MLN-CLA).

The public API; each name lives in the layer that owns it (see DESIGN.md, section 2).
"""

from mlncla.errors import MlnclaError, SourceSpan
from mlncla.model import MLN, Database, Evidence, Signature
from mlncla.structure import learn_structure
from mlncla.syntax import (
    format_database,
    format_mln,
    load_database,
    load_evidence,
    load_mln,
    parse_database,
    parse_mln,
)
from mlncla.version import __version__

__all__ = [
    "MLN",
    "Database",
    "Evidence",
    "MlnclaError",
    "Signature",
    "SourceSpan",
    "__version__",
    "format_database",
    "format_mln",
    "learn_structure",
    "load_database",
    "load_evidence",
    "load_mln",
    "parse_database",
    "parse_mln",
]
