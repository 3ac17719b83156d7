"""Training databases as fully observed worlds.

Every predicate of a training database is closed world: an atom not listed is false (as
in Alchemy's ``learnwts``). ``?`` (unknown) atoms would need EM, which is not supported.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mlncla.errors import EvidenceError
from mlncla.model.evidence import MAX_GROUND_ATOMS, Database, Evidence, extend_signature
from mlncla.model.mln import MLN

__all__ = ["hide", "training_worlds"]


def training_worlds(
    mln: MLN,
    databases: Sequence[Database],
    *,
    separate: bool = False,
    max_atoms: int = MAX_GROUND_ATOMS,
) -> list[Evidence]:
    """One fully observed world per database (``separate``) or one for all of them, each
    of at most ``max_atoms`` ground atoms.

    Separate databases do not share constants (Alchemy's ``-multipleDatabases``); joined
    ones form a single world over the union of their constants.

    Raises
    ------
    EvidenceError
        If a database marks an atom unknown.
    GroundingLimitError
        If a world would have more than ``max_atoms`` ground atoms.
    """
    if not databases:
        raise EvidenceError("no training database given", hint="pass at least one .db")
    everything = [p.name for p in mln.signature.predicates]
    groups = [[db] for db in databases] if separate else [list(databases)]
    # Domains that '+' templates expand over get every database's constants, so that all
    # worlds share one list of formulas; other domains keep each world's own constants.
    plus_domains = {dict(t.variable_domains)[v] for t in mln.templates for v in t.plus_variables}
    union = extend_signature(mln.signature, databases)
    base = mln.signature.with_constants(
        {d: union.domain(d).constants for d in plus_domains if union.has_domain(d)}
    )
    worlds = []
    for group in groups:
        evidence = Evidence.from_databases(
            base, group, closed_world=everything, max_atoms=max_atoms
        )
        unknown = np.flatnonzero(evidence.values == -1)
        if len(unknown):
            literal = next(lit for db in group for lit in db.literals if lit.truth == -1)
            raise EvidenceError(
                f"training data must be fully observed, but {len(unknown)} atom(s) are "
                f"unknown, e.g. {evidence.index.format_atom(int(unknown[0]))}",
                span=literal.span,
                hint="give every training atom a value (remove the '?' lines)",
            )
        worlds.append(evidence)
    return worlds


def hide(world: Evidence, predicates: Sequence[str]) -> Evidence:
    """The same world with every atom of ``predicates`` unknown (for conditional learning)."""
    values = np.array(world.values, dtype=np.int8, copy=True)
    for name in predicates:
        span = world.index.span_of(name)
        values[span.start : span.stop] = -1
    return Evidence(
        world.index,
        values,
        closed_world=world.closed_world - frozenset(predicates),
        query=frozenset(predicates),
        databases=world.databases,
    )
