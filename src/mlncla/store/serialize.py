"""Knowledge Lists to and from JSON (exact: floats are written with ``repr``).

A snapshot holds the whole Knowledge List; :mod:`mlncla.store.deltas` writes only what a
step changed, with the same pieces (domains, declarations, categories) as below.

A triplet is ``[formula, binding, weight, count]``, with a fifth entry, the precision,
when its strategy keeps one (``laplace``), and a sixth, AdaGrad's sum of squared
gradients, when an ``online`` or ``osl`` step trained it (the fifth is then ``null`` if
there is no precision); shorter entries read as before. A category's
full precision matrix (``laplace-full``), when it has one, is ``{"rows": [triplet
positions], "values": base64 of the little-endian float64 matrix, row-major}``.
"""

from __future__ import annotations

import base64
from collections.abc import Sequence
from typing import Any

import numpy as np

from mlncla.errors import MlnclaError
from mlncla.knowledge.knowledge_list import (
    KnowledgeCategory,
    KnowledgeList,
    PrecisionMatrix,
    template_text,
)
from mlncla.knowledge.strategies import Triplet
from mlncla.model.mln import FormulaTemplate
from mlncla.model.signature import Domain, PredicateDecl, Signature
from mlncla.syntax.model_files import parse_mln
from mlncla.syntax.printer import format_declaration, format_weight

__all__ = [
    "FORMAT",
    "category_to_json",
    "domain_from_json",
    "domain_to_json",
    "knowledge_from_json",
    "knowledge_to_json",
    "parse_knowledge",
]

FORMAT = 1


def domain_to_json(domain: Domain) -> dict[str, Any]:
    """A domain as JSON: its name, whether it was declared, and its constants."""
    return {"name": domain.name, "declared": domain.declared, "constants": list(domain.constants)}


def domain_from_json(data: dict[str, Any]) -> Domain:
    """The domain written by :func:`domain_to_json`."""
    return Domain(data["name"], tuple(data["constants"]), bool(data["declared"]))


def category_to_json(category: KnowledgeCategory) -> dict[str, Any]:
    """A knowledge category as JSON: its index, domains, templates (formula text, weight, hard),
    triplets as ``[text, binding, weight, count, precision?, accumulator?]`` and, if kept, its
    precision matrix (row positions and base64 little-endian doubles)."""
    return {
        "index": category.index,
        "domains": sorted(category.domains),
        "templates": [
            {"formula": template_text(t), "weight": t.weight, "hard": t.hard}
            for t in category.templates
        ],
        "triplets": [
            [text, [list(pair) for pair in binding], t.weight, t.count, *_extras(t)]
            for (text, binding), t in category.triplets.items()
        ],
        **_matrix_to_json(category),
    }


def _extras(triplet: Triplet) -> list[float | None]:
    """A triplet's optional entries: [precision, accumulator], trailing Nones left out."""
    if triplet.accumulator is not None:
        return [triplet.precision, triplet.accumulator]
    return [] if triplet.precision is None else [triplet.precision]


def _optional(rest: list[Any], position: int) -> float | None:
    value = rest[position] if len(rest) > position else None
    return None if value is None else float(value)


def _matrix_to_json(category: KnowledgeCategory) -> dict[str, Any]:
    matrix = category.precision_matrix
    if matrix is None:
        return {}
    position = {key: k for k, key in enumerate(category.triplets)}
    values = np.ascontiguousarray(matrix.values, dtype="<f8").tobytes()
    return {
        "precision_matrix": {
            "rows": [position[key] for key in matrix.keys],
            "values": base64.b64encode(values).decode("ascii"),
        }
    }


def _matrix_from_json(data: dict[str, Any] | None, keys: list[Any]) -> PrecisionMatrix | None:
    if data is None:
        return None
    rows = [keys[k] for k in data["rows"]]
    values = np.frombuffer(base64.b64decode(data["values"]), dtype="<f8").astype(np.float64)
    return PrecisionMatrix(tuple(rows), values.reshape(len(rows), len(rows)))


def knowledge_to_json(knowledge: KnowledgeList) -> dict[str, Any]:
    """A Knowledge List as JSON: the format number, domains, predicate declarations, next category
    index and categories (read back by :func:`knowledge_from_json`)."""
    sig = knowledge.signature
    return {
        "format": FORMAT,
        "domains": [domain_to_json(d) for d in sig.domains],
        "predicates": [format_declaration(p) for p in sig.predicates],
        "next_index": knowledge.next_index,
        "categories": [category_to_json(c) for c in knowledge.categories],
    }


def check_format(data: dict[str, Any]) -> None:
    """Raises MlnclaError if ``data`` has another format version."""
    if data.get("format") != FORMAT:
        raise MlnclaError(
            f"knowledge format {data.get('format')!r} is not supported (expected {FORMAT})",
            hint="export it with the mlncla version that wrote it, or re-create the KB",
        )


def knowledge_from_json(data: dict[str, Any]) -> KnowledgeList:
    """Rebuild a Knowledge List; templates are re-parsed against its declarations.

    Raises
    ------
    MlnclaError
        If the data has another format version.
    """
    check_format(data)
    domains = tuple(domain_from_json(d) for d in data["domains"])
    predicates, categories = parse_knowledge(domains, data["predicates"], data["categories"])
    return KnowledgeList(Signature(domains, predicates), categories, int(data["next_index"]))


def parse_knowledge(
    domains: Sequence[Domain],
    declarations: Sequence[str] | None,
    categories: Sequence[dict[str, Any]],
    predicates: tuple[PredicateDecl, ...] = (),
) -> tuple[tuple[PredicateDecl, ...], tuple[KnowledgeCategory, ...]]:
    """Predicate ``declarations`` (or the given ``predicates`` when None) and categories,
    parsed in one go against ``domains``: formula constants are looked up in them, so
    the domains (every object seen) are never written out as text."""
    lines = list(declarations or ())
    for category in categories:
        for template in category["templates"]:
            weight = template["weight"]
            prefix = "" if weight is None or template["hard"] else f"{format_weight(weight)} "
            lines.append(prefix + template["formula"])
    given = Signature(tuple(Domain(d.name, d.constants) for d in domains))
    if declarations is None:
        given = Signature(given.domains, predicates)
    parsed = parse_mln("\n".join(lines) + "\n", path="<knowledge base>", signature=given)
    templates = iter(parsed.templates)
    built = []
    for category in categories:
        own: list[FormulaTemplate] = [next(templates) for _ in category["templates"]]
        triplets = {
            (text, tuple((pair[0], pair[1]) for pair in binding)): Triplet(
                float(w), float(z), _optional(rest, 0), _optional(rest, 1)
            )
            for text, binding, w, z, *rest in category["triplets"]
        }
        built.append(
            KnowledgeCategory(
                int(category["index"]),
                frozenset(category["domains"]),
                tuple(own),
                triplets,
                _matrix_from_json(category.get("precision_matrix"), list(triplets)),
            )
        )
    return parsed.signature.predicates, tuple(built)
