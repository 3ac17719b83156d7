"""Knowledge Lists to and from JSON (exact: floats are written with ``repr``)."""

from __future__ import annotations

from typing import Any

from mlncla.errors import MlnclaError
from mlncla.knowledge.knowledge_list import KnowledgeCategory, KnowledgeList, template_text
from mlncla.knowledge.strategies import Triplet
from mlncla.model.signature import Domain, Signature
from mlncla.syntax.mln_parser import parse_mln
from mlncla.syntax.printer import format_declaration, format_domain, format_weight

__all__ = ["FORMAT", "knowledge_from_json", "knowledge_to_json"]

FORMAT = 1


def knowledge_to_json(knowledge: KnowledgeList) -> dict[str, Any]:
    sig = knowledge.signature
    return {
        "format": FORMAT,
        "domains": [
            {"name": d.name, "declared": d.declared, "constants": list(d.constants)}
            for d in sig.domains
        ],
        "predicates": [format_declaration(p) for p in sig.predicates],
        "next_index": knowledge.next_index,
        "categories": [
            {
                "index": c.index,
                "domains": sorted(c.domains),
                "templates": [
                    {"formula": template_text(t), "weight": t.weight, "hard": t.hard}
                    for t in c.templates
                ],
                "triplets": [
                    [text, [list(pair) for pair in binding], t.weight, t.count]
                    for (text, binding), t in c.triplets.items()
                ],
            }
            for c in knowledge.categories
        ],
    }


def knowledge_from_json(data: dict[str, Any]) -> KnowledgeList:
    """Rebuild a Knowledge List; templates are re-parsed against its declarations.

    Raises
    ------
    MlnclaError
        If the data has another format version.
    """
    if data.get("format") != FORMAT:
        raise MlnclaError(
            f"knowledge format {data.get('format')!r} is not supported (expected {FORMAT})",
            hint="export it with the mlncla version that wrote it, or re-create the KB",
        )
    domains = tuple(
        Domain(d["name"], tuple(d["constants"]), bool(d["declared"])) for d in data["domains"]
    )
    # Parse declarations and every template in one go; all domains are written out in
    # full so that each formula constant is found where it belongs.
    lines = [format_domain(Domain(d.name, d.constants)) for d in domains]
    lines += list(data["predicates"])
    owners: list[tuple[int, dict[str, Any]]] = []
    for k, category in enumerate(data["categories"]):
        for template in category["templates"]:
            owners.append((k, template))
            weight = template["weight"]
            prefix = "" if weight is None or template["hard"] else f"{format_weight(weight)} "
            lines.append(prefix + template["formula"])
    parsed = parse_mln("\n".join(lines) + "\n", path="<knowledge base>")
    signature = Signature(domains, parsed.signature.predicates)
    templates: list[list[Any]] = [[] for _ in data["categories"]]
    for (k, _), template in zip(owners, parsed.templates, strict=True):
        templates[k].append(template)
    categories = []
    for k, category in enumerate(data["categories"]):
        triplets = {
            (text, tuple((pair[0], pair[1]) for pair in binding)): Triplet(float(w), float(z))
            for text, binding, w, z in category["triplets"]
        }
        categories.append(
            KnowledgeCategory(
                int(category["index"]),
                frozenset(category["domains"]),
                tuple(templates[k]),
                triplets,
            )
        )
    return KnowledgeList(signature, tuple(categories), int(data["next_index"]))
