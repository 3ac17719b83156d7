"""Structure layer: clause refinement, WPLL scoring, beam search (Kok & Domingos 2005), and
discriminative search of ``+`` templates by held-out CLL."""

from mlncla.structure.learn import LearnedClause, StructureResult, learn_structure
from mlncla.structure.options import StructureError, StructureOptions

__all__ = [
    "LearnedClause",
    "StructureError",
    "StructureOptions",
    "StructureResult",
    "learn_structure",
]
