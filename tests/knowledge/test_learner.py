from __future__ import annotations

from pathlib import Path

import pytest

from mlncla.errors import DeclarationError, UndeclaredPredicateError
from mlncla.experiments import roc_auc
from mlncla.knowledge import CumulativeLearner, LearnerConfig
from mlncla.model import Database
from mlncla.syntax import load_database, load_mln, parse_database, parse_mln
from mlncla.syntax.printer import format_formula

QUERY = ("HasAffordance",)


def batches(zhu2014: Path, size: int = 5) -> list[Database]:
    train = load_database(zhu2014 / "train.db")
    objects = list(dict.fromkeys(lit.args[0] for lit in train.literals))
    return [
        Database(tuple(lit for lit in train.literals if lit.args[0] in set(objects[i : i + size])))
        for i in range(0, len(objects), size)
    ]


def test_eight_steps_of_five_objects(zhu2014: Path) -> None:
    mln = load_mln(zhu2014 / "affordance.mln")
    learner = CumulativeLearner.from_mln(mln, LearnerConfig(strategy="balanced", query=QUERY))
    steps = batches(zhu2014)
    assert len(steps) == 8
    for step in steps:
        report = learner.learn(evidence=step)
        assert report.mode == "weights"
        assert report.categories_touched == (1, 2, 3, 4)
        assert report.methods == {
            1: "discriminative",
            2: "discriminative",
            3: "discriminative",
            4: "discriminative",
        }
        assert (
            report.unknown["predicates"] == [] and len(report.unknown["constants"]["object"]) == 5
        )
    assert [c.index for c in learner.knowledge.categories] == [1, 2, 3, 4]
    assert len(learner.knowledge.signature.domain("object")) == 40
    result = learner.query(load_database(zhu2014 / "test.db"))
    assert len(result.atoms) == 330 and result.exact.all()
    truth_db = load_database(zhu2014 / "test_truth.db")
    truth = {f"{lit.predicate}({','.join(lit.args)})" for lit in truth_db.literals}
    auc = roc_auc([n in truth for n in result.names()], result.probabilities)
    assert 0.85 <= auc <= 1.0


def test_balanced_counts_accumulate_and_naive_overwrites(zhu2014: Path) -> None:
    mln = load_mln(zhu2014 / "affordance.mln")
    first, second = batches(zhu2014)[:2]
    counts = {}
    for strategy in ("balanced", "naive", "conservative"):
        learner = CumulativeLearner.from_mln(mln, LearnerConfig(strategy=strategy, query=QUERY))
        a = learner.learn(evidence=first)
        b = learner.learn(evidence=second)
        row_a = next(
            r for r in a.formulas if r.formula == "IsA(o, Animal) => HasAffordance(o, Ride)"
        )
        row_b = next(r for r in b.formulas if r.formula == row_a.formula)
        counts[strategy] = (row_a.count_after, row_b.count_step, row_b.count_after, row_b.kept)
        if strategy == "naive":
            assert row_b.weight_after == row_b.weight_trained
    z1, z2, after, kept = counts["balanced"]
    assert after == z1 + z2 and kept == "blend"
    z1, z2, after, kept = counts["naive"]
    assert after == z2 and kept == "new"
    z1, z2, after, kept = counts["conservative"]
    assert after == max(z1, z2) and kept == ("new" if z2 > z1 else "old")


def test_step_with_new_predicate_and_formula_creates_a_category() -> None:
    base = parse_mln(
        "affordance = {Ride, Lift}\nIsA(object, category)\nHasAffordance(object, affordance)\n"
        "IsA(o, +c) => HasAffordance(o, +a)\n"
    )
    learner = CumulativeLearner.from_mln(base, LearnerConfig(query=QUERY))
    learner.learn(evidence=parse_database("IsA(Horse, Animal)\nHasAffordance(Horse, Ride)\n"))
    new = parse_mln(
        "weight = {W1, W4}\nHasWeight(object, weight)\nHasWeight(o, +w) => HasAffordance(o, +a)\n",
        signature=learner.knowledge.signature,
    )
    db = parse_database("HasWeight(Horse, W4)\nHasAffordance(Horse, Ride)\nIsA(Horse, Animal)\n")
    report = learner.learn(new, db)
    assert report.unknown["predicates"] == ["HasWeight"]
    assert report.unknown["domains"] == ["weight"]
    assert report.categories_created == (2,)
    assert report.categories_touched == (1, 2)
    names = {r.formula for r in report.formulas if r.category == 2}
    assert "HasWeight(o, W4) => HasAffordance(o, Ride)" in names


def test_new_predicate_without_formula_gets_a_zero_unit_triplet() -> None:
    learner = CumulativeLearner.from_mln(parse_mln("P(t)\n1 P(x)\n"), LearnerConfig())
    extra = parse_mln("Q(t, u)\n", signature=learner.knowledge.signature)
    report = learner.learn(extra)
    assert report.mode == "none"
    # {t} is a subset of {t, u}: P's category is merged into the new one
    (category,) = learner.knowledge.categories
    assert category.domains == {"t", "u"}
    triplet = category.triplets[("Q(a1, a2)", ())]
    assert (triplet.weight, triplet.count) == (0.0, 0.0)
    assert report.categories_merged == ((1, 2),)


def test_new_affordance_constant_creates_new_formulas() -> None:
    base = parse_mln(
        "affordance = {Ride}\nIsA(object, category)\nHasAffordance(object, affordance)\n"
        "IsA(o, +c) => HasAffordance(o, +a)\n"
    )
    learner = CumulativeLearner.from_mln(base, LearnerConfig(query=QUERY))
    learner.learn(evidence=parse_database("IsA(Horse, Animal)\nHasAffordance(Horse, Ride)\n"))
    report = learner.learn(evidence=parse_database("IsA(Ball, Toy)\nHasAffordance(Ball, Juggle)\n"))
    assert report.unknown["constants"] == {
        "object": ["Ball"],
        "category": ["Toy"],
        "affordance": ["Juggle"],
    }
    assert learner.knowledge.triplet_count() == 4  # {Animal, Toy} x {Ride, Juggle}


def test_bad_steps_change_nothing(zhu2014: Path) -> None:
    mln = load_mln(zhu2014 / "affordance.mln")
    learner = CumulativeLearner.from_mln(mln, LearnerConfig(query=QUERY))
    learner.learn(evidence=batches(zhu2014)[0])
    before = learner.knowledge
    with pytest.raises(UndeclaredPredicateError, match="did you mean 'HasWeight'"):
        learner.learn(evidence=parse_database("HasWeigth(Cat, W2)\n", path="step.db"))
    with pytest.raises(DeclarationError, match="declared as IsA"):
        learner.learn(parse_mln("IsA(object, size)\n"))
    assert learner.knowledge is before


def test_query_grounds_only_the_query_objects(zhu2014: Path) -> None:
    mln = load_mln(zhu2014 / "affordance.mln")
    learner = CumulativeLearner.from_mln(mln, LearnerConfig(query=QUERY))
    learner.learn(evidence=batches(zhu2014)[0])
    result = learner.query(parse_database("IsA(Camel, Animal)\nHasWeight(Camel, W4)\n"))
    assert {name.split("(")[1].split(",")[0] for name in result.names()} == {"Camel"}
    assert len(result.atoms) == 15


CHAIN = "kind = {Toy, Tool}\naction = {Throw}\nKind(object, kind)\nAff(object, action)\n"


def test_a_step_without_query_atoms_does_not_retrain_the_category() -> None:
    # The formulas experiment's case: 'Kind => Kind' joins the category of 'Kind => Aff'
    # with a database of Kind atoms only; retraining that category against an all-false
    # Aff would drag its weights negative.
    mln = parse_mln(CHAIN + "Kind(o, +k) => Aff(o, +a)\n")
    learner = CumulativeLearner.from_mln(mln, LearnerConfig(query=("Aff",)))
    learner.learn(evidence=parse_database("Kind(B1, Toy)\nAff(B1, Throw)\n"))
    before = {k: t for c in learner.knowledge.categories for k, t in c.triplets.items()}
    assert before[("Kind(o, +k) => Aff(o, +a)", (("k", "Toy"), ("a", "Throw")))].weight > 0
    report = learner.learn(
        parse_mln(CHAIN + "Kind(o, +k1) => Kind(o, +k2)\n"),
        parse_database("Kind(B2, Toy)\nKind(B3, Toy)\n"),
    )
    assert report.categories_touched == () and report.categories_untrained == (1,)
    after = {k: t for c in learner.knowledge.categories for k, t in c.triplets.items()}
    assert {k: after[k] for k in before} == before
    assert all(f.kept in ("untrained", "added") for f in report.formulas)


def test_stored_prior_is_the_default_and_carries_the_weights() -> None:
    # One formula, stored weight 5, a step that says nothing about it (Q(A) is
    # true whatever the formula's weight, because P(A) is false): the weight stays at
    # the MAP of the prior centred on 5, i.e. 5; centred on 0 it falls to 0.
    mln = parse_mln("t = {A}\nP(t)\nQ(t)\n5 P(x) => Q(x)\n")
    step = parse_database("!P(A)\nQ(A)\n")
    for prior_mean, expected in (("stored", 5.0), ("zero", 0.0)):
        config = LearnerConfig(
            query=("Q",),
            strategy="naive",
            prior_mean=prior_mean,
            structure_threshold=None,
            unit_clauses=False,
        )
        learner = CumulativeLearner.from_mln(mln, config)
        learner.learn(evidence=step)
        (category,) = learner.knowledge.categories
        (triplet,) = category.triplets.values()
        assert triplet.weight == pytest.approx(expected, abs=1e-5)
    assert LearnerConfig().prior_mean == "stored"


def test_unit_clauses_are_trained_per_category_and_stored(zhu2014: Path) -> None:
    from mlncla.store.serialize import knowledge_from_json, knowledge_to_json

    mln = load_mln(zhu2014 / "affordance.mln")
    config = LearnerConfig(query=QUERY, unit_clauses=True)
    learner = CumulativeLearner.from_mln(mln, config)
    first, second = batches(zhu2014)[:2]
    learner.learn(evidence=first)
    learner.learn(evidence=second)
    units = {
        c.index: [
            (k, t) for k, t in c.triplets.items() if k[1][:1] == (("#category", str(c.index)),)
        ]
        for c in learner.knowledge.categories
    }
    assert all(len(found) == 1 for found in units.values())
    for [(key, triplet)] in units.values():
        assert key[0] == "HasAffordance(a1, a2)" and triplet.count > 0
    # The query MLN holds one unit clause per category, each with its own weight.
    full = learner.to_mln()
    unit_weights = [
        w
        for f, w in zip(full.formulas, full.weights, strict=True)
        if format_formula(f.formula) == "HasAffordance(a1, a2)"
    ]
    assert sorted(unit_weights) == sorted(t.weight for [(_, t)] in units.values())
    assert knowledge_from_json(knowledge_to_json(learner.knowledge)) == learner.knowledge


def test_reprs_are_short_summaries(zhu2014: Path) -> None:
    learner = CumulativeLearner.from_mln(
        load_mln(zhu2014 / "affordance.mln"), LearnerConfig(query=QUERY)
    )
    learner.learn(evidence=batches(zhu2014)[0])
    result = learner.query(load_database(zhu2014 / "test.db"))
    assert repr(learner.knowledge) == (
        "KnowledgeList(4 categories, 1,414 triplets, 5 predicates, 6 domains)"
    )
    assert repr(learner.knowledge.categories[0]) == (
        "KnowledgeCategory(1, {affordance, category, object}, 2 templates, 814 triplets)"
    )
    assert repr(learner).startswith("CumulativeLearner(strategy balanced, prior N(stored")
    assert repr(result).startswith("InferenceResult(marginals of 330 atoms, method auto, 330")
    assert max(len(repr(x)) for x in (learner, learner.knowledge, result)) < 300
