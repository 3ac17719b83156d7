"""World assumptions made explicit: which are chosen, and what they meant for the answer.

Each evidence predicate is answered under one assumption: *closed world* (atoms the
evidence does not list are false; Alchemy's default for a predicate in the evidence),
*open world* (they are unknown and summed over; Alchemy's default for a predicate the
evidence never mentions) or, for a predicate declared with a ``!`` block, a *functional
block* (exactly one value is true; an object with no listed value has its value summed
over, weighted by its probability).

The case that changes answers without a word is a queried object with no atom of a
predicate that a formula links to the query: ``Mug`` has no ``HasWeight`` atom, and
``HasWeight(o,+w) => HasAffordance(o,+a)`` joins the two through ``o``. Open world, the
model then sums over every weight *independently* (it may believe the mug has all four);
a functional block sums over one weight at a time; closed world says it has none.
:func:`assumption_warnings` names the objects, the predicate and the assumption taken.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import NDArray

from mlncla.errors import SemanticError
from mlncla.logic.analysis import atoms
from mlncla.logic.formula import Variable
from mlncla.model.evidence import Evidence
from mlncla.model.mln import MLN
from mlncla.model.signature import Signature
from mlncla.model.typing import undeclared_predicate
from mlncla.numeric import unique_integers
from mlncla.options import sequence

__all__ = ["assumption_warnings", "check_world_options", "world_of"]

# Objects named in one warning; the rest are counted.
SHOWN = 6


def check_world_options(
    signature: Signature,
    query: Iterable[str],
    closed_world: Iterable[str] = (),
    open_world: Iterable[str] = (),
) -> None:
    """Validate per-predicate world overrides against the declarations and the query.

    Raises
    ------
    UndeclaredPredicateError
        An unknown name (with the closest declared one).
    SemanticError
        A query predicate made closed world, or a predicate both open and closed.

    >>> from mlncla.model.signature import PredicateDecl
    >>> sig = Signature().with_predicate(PredicateDecl("HasWeight", ("object", "weight")))
    >>> try:
    ...     check_world_options(sig, [], closed_world=["HasWieght"])
    ... except KeyError as error:
    ...     print(error)
    predicate 'HasWieght' is not declared; did you mean 'HasWeight'?
    """
    closed = list(sequence(closed_world, "closed_world", of="predicate names"))
    opened = list(sequence(open_world, "open_world", of="predicate names"))
    query = sequence(query, "query", of="predicate names")
    for name in closed + opened:
        if not signature.has_predicate(name):
            raise undeclared_predicate(name, signature, None)
    queried = sorted(set(closed) & set(query))
    if queried:
        raise SemanticError(
            f"query predicate '{queried[0]}' cannot be closed world",
            hint="query predicates are always open world; drop it from closed_world",
        )
    both = sorted(set(closed) & set(opened))
    if both:
        raise SemanticError(
            f"predicate '{both[0]}' is given as both closed world and open world",
            hint="give each predicate one assumption",
        )


def world_of(evidence: Evidence, predicate: str) -> str:
    """``"closed world"``, ``"a functional block"`` or ``"open world"``: how ``predicate``'s
    atoms that the evidence does not list are treated."""
    if predicate in evidence.closed_world:
        return "closed world"
    if evidence.signature.predicate(predicate).block is not None:
        return "a functional block"
    return "open world"


_MEANING = {
    "closed world": ": its atoms are taken as false for {them}",
    "a functional block": " (exactly one value is true), so the answer is averaged over "
    "{their} {domain} values, each weighted by its probability",
    "open world": ": its atoms are unknown and summed over independently (several "
    "{domain} values may be true at once); declare it functional "
    "({declaration}) or pass it as closed world to say otherwise",
}


def _links(mln: MLN, query: frozenset[str]) -> set[tuple[str, int, str, int]]:
    """(query predicate, argument, evidence predicate, argument) pairs that some formula
    joins through one variable."""
    found: set[tuple[str, int, str, int]] = set()
    # Formulas of one skeleton (a learned model's 1,414 lines fall into six) have their
    # variables in the same places: the first of each stands for the rest.
    same = {t for _, members, _ in mln.skeleton_shapes for t in members[1:]}
    for index, template in enumerate(mln.templates):
        if index in same:
            continue
        used = list(atoms(template.formula))
        for q in used:
            if q.predicate not in query:
                continue
            for p in used:
                if p.predicate in query:
                    continue
                for i, qa in enumerate(q.args):
                    for j, pa in enumerate(p.args):
                        if isinstance(qa, Variable) and isinstance(pa, Variable) and qa == pa:
                            found.add((q.predicate, i, p.predicate, j))
    return found


def _arguments(
    evidence: Evidence, atom_ids: NDArray[np.int64], predicate: str
) -> list[NDArray[np.intp]]:
    """Per argument, the constant positions of ``atom_ids`` (all of ``predicate``)."""
    index = evidence.index
    local = atom_ids - index.offsets[predicate]
    return list(np.unravel_index(local, index.shapes[predicate]))


def assumption_warnings(mln: MLN, evidence: Evidence, query_atoms: NDArray[np.int64]) -> list[str]:
    """One message per evidence predicate that some queried objects have no atom of,
    when a formula links it to the query: the objects, the predicate, the assumption.

    Only objects the evidence describes (in any atom) count: a query with no evidence
    about an object is not a partial observation of it.

    ``query_atoms`` are the ids of the inferred (unknown) query atoms.
    """
    if not len(query_atoms):
        return []
    links = sorted(_links(mln, evidence.query))
    if not links:
        return []
    index = evidence.index
    signature = evidence.signature
    # An object with an atom of the predicate in any argument is not unobserved for it
    # (the first person of a Next(x, y) chain is in no second argument); only linked
    # predicates' constants are collected: evidence can be large.
    listed: dict[str, set[str]] = {p: set() for _, _, p, _ in links}
    described: set[str] = set()  # constants the evidence says anything about
    for db in evidence.databases:
        for lit in db.literals:
            described.update(lit.args)
            if lit.predicate in listed:
                listed[lit.predicate].update(lit.args)
    missing: dict[str, dict[str, None]] = {}
    domains: dict[str, str] = {}
    for q, i, p, _ in links:
        span = index.span_of(q)
        ids = query_atoms[(query_atoms >= span.start) & (query_atoms < span.stop)]
        if not len(ids):
            continue
        domain = signature.predicate(q).domains[i]
        constants = signature.domain(domain).constants
        seen = listed[p]
        for k in unique_integers(_arguments(evidence, ids, q)[i]).tolist():
            if constants[k] not in seen and constants[k] in described:
                missing.setdefault(p, {})[constants[k]] = None
                domains[p] = domain
    return [_message(evidence, p, list(objects), domains[p]) for p, objects in missing.items()]


def _message(evidence: Evidence, predicate: str, objects: Sequence[str], domain: str) -> str:
    decl = evidence.signature.predicate(predicate)
    world = world_of(evidence, predicate)
    value = decl.domains[decl.block if decl.block is not None else -1]
    shown = ", ".join(objects[:SHOWN]) + (", ..." if len(objects) > SHOWN else "")
    marked = [f"{d}!" if k == decl.arity - 1 else d for k, d in enumerate(decl.domains)]
    count = len(objects)
    meaning = _MEANING[world].format(
        domain=value,
        declaration=f"{decl.name}({', '.join(marked)})",
        them="it" if count == 1 else "them",
        their="its" if count == 1 else "their",
    )
    return (
        f"{count} queried {domain}{'' if count == 1 else 's'} ({shown}) "
        f"{'has' if count == 1 else 'have'} no {predicate} atom; {predicate} is {world}"
        f"{meaning}"
    )
