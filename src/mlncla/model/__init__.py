"""Model layer: signatures, MLNs (formulas and weight arrays) and evidence (int8 arrays)."""

from mlncla.model.evidence import (
    AtomIndex,
    Database,
    Evidence,
    GroundLiteral,
    Truth,
    extend_signature,
)
from mlncla.model.mln import MLN, FormulaTemplate, MLNFormula
from mlncla.model.signature import Domain, PredicateDecl, Signature
from mlncla.model.typing import FormulaTyping, check_formula

__all__ = [
    "MLN",
    "AtomIndex",
    "Database",
    "Domain",
    "Evidence",
    "FormulaTemplate",
    "FormulaTyping",
    "GroundLiteral",
    "MLNFormula",
    "PredicateDecl",
    "Signature",
    "Truth",
    "check_formula",
    "extend_signature",
]
