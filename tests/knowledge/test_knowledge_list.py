"""Knowledge Lists and Categories: the paper's examples, category creation and merging."""

from __future__ import annotations

from pathlib import Path

from mlncla.knowledge import STRATEGIES, KnowledgeList, Triplet, domain_set
from mlncla.syntax import load_mln, parse_mln

BALANCED = STRATEGIES.get("balanced")


def test_example_1_knowledge_list() -> None:
    mln = parse_mln(
        "object = {Ball, Glass, Shoe, Chair}\nshape = {Round, Sphere, Cylinder, Cube}\n"
        "action = {Push, Throw, Pull, Open}\nShape(object, shape)\nAffordance(object, action)\n"
    )
    knowledge = KnowledgeList.from_mln(mln, BALANCED)
    sig = knowledge.signature
    assert [p.name for p in sig.predicates] == ["Shape", "Affordance"]
    assert sig.predicate("Shape").domains == ("object", "shape")
    assert sig.domain("action").constants == ("Push", "Throw", "Pull", "Open")
    assert knowledge.categories == ()


def test_example_2_category_with_two_triplets() -> None:
    mln = parse_mln(
        "size = {Large, Small}\naction = {Push, Throw}\nSize(object, size)\n"
        "Affordance(object, action)\n"
        "0.563 Size(o, Large) => Affordance(o, Push)\n"
        "-1.27 Size(o, Small) => !Affordance(o, Throw)\n"
    )
    knowledge = KnowledgeList.from_mln(mln, BALANCED)
    (category,) = knowledge.categories
    assert category.domains == {"object", "size", "action"}
    keys = list(category.triplets)
    assert [k[0] for k in keys] == [
        "Size(o, Large) => Affordance(o, Push)",
        "Size(o, Small) => !Affordance(o, Throw)",
    ]
    assert [t.weight for t in category.triplets.values()] == [0.563, -1.27]
    # counts come from learning; the example's 8 and 4 are what two databases gave
    counted = knowledge.with_triplets({keys[0]: Triplet(0.563, 8), keys[1]: Triplet(-1.27, 4)})
    assert [t.count for t in counted.categories[0].triplets.values()] == [8, 4]


def test_affordance_mln_has_four_categories_formula_5_merged(zhu2014: Path) -> None:
    mln = load_mln(zhu2014 / "affordance.mln")
    knowledge = KnowledgeList.from_mln(mln, BALANCED)
    sets = [sorted(c.domains) for c in knowledge.categories]
    assert sets == [
        ["affordance", "category", "object"],
        ["affordance", "attribute", "object"],
        ["affordance", "object", "weight"],
        ["affordance", "object", "size"],
    ]
    assert domain_set(mln.templates[4], mln.signature) == {"object", "category"}
    first = knowledge.categories[0]
    assert len(first.templates) == 2 and len(first.triplets) == 330 + 484
    assert [c.index for c in knowledge.categories] == [1, 2, 3, 4]
    assert knowledge.triplet_count() == 1414


def test_subset_category_merges_into_superset_and_indices_stay() -> None:
    mln = parse_mln("A(t)\nB(t, u)\nC(t, u, v)\n1 A(x)\n2 B(x, y)\n")
    knowledge = KnowledgeList.from_mln(mln, BALANCED)
    # {t} is a subset of {t, u}: merged into B's category (index 2), index 1 retired
    assert [(c.index, sorted(c.domains)) for c in knowledge.categories] == [(2, ["t", "u"])]
    grown = knowledge.with_templates(parse_mln("C(t, u, v)\n3 C(x, y, z)\n").templates, BALANCED)
    assert [(c.index, sorted(c.domains)) for c in grown.categories] == [(3, ["t", "u", "v"])]
    assert grown.next_index == 4
    extra = parse_mln("D(w)\n1 D(x)\n")
    again = KnowledgeList(
        grown.signature.with_predicate(extra.signature.predicate("D")),
        grown.categories,
        grown.next_index,
    ).with_templates(extra.templates, BALANCED)
    assert [c.index for c in again.categories] == [3, 4]


def test_new_constants_expand_templates_and_keep_learned_triplets() -> None:
    mln = parse_mln(
        "category = {Animal}\naffordance = {Ride}\nIsA(object, category)\n"
        "HasAffordance(object, affordance)\nIsA(o, +c) => HasAffordance(o, +a)\n"
    )
    knowledge = KnowledgeList.from_mln(mln, BALANCED)
    (key,) = knowledge.categories[0].triplets
    learned = knowledge.with_triplets({key: Triplet(1.5, 12)})
    bigger = learned.signature.with_constants({"affordance": ["Grasp"], "category": ["Tool"]})
    grown = learned.with_signature(bigger)
    triplets = grown.categories[0].triplets
    assert len(triplets) == 4
    assert triplets[key] == Triplet(1.5, 12)
    assert sorted(t.count for t in triplets.values()) == [0, 0, 0, 12]


def test_to_mln_round_trips_weights() -> None:
    mln = parse_mln("t = {A, B}\nP(t)\nQ(t)\n0.5 P(x) => Q(x)\n-1 Q(x)\nP(x) ^ Q(x).\n")
    knowledge = KnowledgeList.from_mln(mln, BALANCED)
    back, keys = knowledge.to_mln()
    assert back.weights.tolist() == [0.5, -1.0, 0.0]
    assert back.hard.tolist() == [False, False, True]
    assert keys[2] == ("P(x) ^ Q(x).", ())
