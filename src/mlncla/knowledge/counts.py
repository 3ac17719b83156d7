"""Evidence counts z: how much of a step's database a formula's new weight rests on.

``predicate`` (the paper's): the number of ground atoms in the database whose predicate
occurs in the formula. ``literal``: only the atoms that unify with one of the formula's
literals (same predicate, and equal wherever the literal has a constant), each atom
counted once.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from mlncla.logic.analysis import atoms, predicates
from mlncla.logic.formula import Constant
from mlncla.model.evidence import Database
from mlncla.model.mln import MLN

__all__ = ["COUNT_MODES", "evidence_counts"]

COUNT_MODES = ("predicate", "literal")


def evidence_counts(
    mln: MLN, databases: Sequence[Database], mode: str = "predicate"
) -> NDArray[np.float64]:
    """z of every formula of ``mln`` (aligned with its formulas) for this step's data."""
    if mode not in COUNT_MODES:
        raise ValueError(f"unknown evidence count mode {mode!r} (valid: {', '.join(COUNT_MODES)})")
    literals = [lit for db in databases for lit in db.literals]
    if mode == "predicate":
        per_predicate = Counter(lit.predicate for lit in literals)
        per_template = [
            float(sum(per_predicate[p] for p in predicates(t.formula))) for t in mln.templates
        ]
        return np.array([per_template[f.template] for f in mln.formulas], dtype=np.float64)
    by_predicate: dict[str, set[tuple[str, ...]]] = {}
    for lit in literals:
        by_predicate.setdefault(lit.predicate, set()).add(lit.args)
    counts = np.zeros(len(mln.formulas))
    for i, f in enumerate(mln.formulas):
        matched: set[tuple[str, tuple[str, ...]]] = set()
        for atom in atoms(f.formula):
            fixed = [(k, t.name) for k, t in enumerate(atom.args) if isinstance(t, Constant)]
            for args in by_predicate.get(atom.predicate, ()):
                if all(args[k] == name for k, name in fixed):
                    matched.add((atom.predicate, args))
        counts[i] = len(matched)
    return counts
