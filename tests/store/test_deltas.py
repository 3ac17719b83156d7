"""Steps stored as deltas: exact, bounded, and no bigger when more objects were seen."""

from __future__ import annotations

import itertools
import sqlite3
from pathlib import Path

from mlncla.knowledge import CumulativeLearner, KnowledgeList, LearnerConfig
from mlncla.store import KnowledgeBase, StoreOptions
from mlncla.store.deltas import apply_delta, knowledge_delta
from mlncla.syntax import load_mln, parse_database, parse_mln
from tests.knowledge.test_learner import batches

CONFIG = LearnerConfig(strategy="balanced", query=("HasAffordance",))


def _round_trips(base: KnowledgeList, new: KnowledgeList) -> None:
    assert apply_delta(base, knowledge_delta(base, new)) == new
    assert apply_delta(new, knowledge_delta(new, base)) == base  # backwards, as an undo


def test_every_kind_of_step_round_trips() -> None:
    model = parse_mln(
        "affordance = {Ride, Lift}\nIsA(object, category)\nHasAffordance(object, affordance)\n"
        "IsA(o, +c) => HasAffordance(o, +a)\n"
    )
    learner = CumulativeLearner.from_mln(model, LearnerConfig(query=("HasAffordance",)))
    states = [learner.knowledge]
    learner.learn(evidence=parse_database("IsA(Horse, Animal)\nHasAffordance(Horse, Ride)\n"))
    states.append(learner.knowledge)
    # new constants in a declared domain, a new category constant: templates re-expand
    learner.learn(evidence=parse_database("IsA(Ball, Toy)\nHasAffordance(Ball, Juggle)\n"))
    states.append(learner.knowledge)
    # a new predicate, domain and formula: a new category
    extra = parse_mln(
        "weight = {W1, W4}\nHasWeight(object, weight)\nHasWeight(o, +w) => HasAffordance(o, +a)\n",
        signature=learner.knowledge.signature,
    )
    learner.learn(extra, parse_database("HasWeight(Horse, W4)\nHasAffordance(Horse, Ride)\n"))
    states.append(learner.knowledge)
    for base, new in itertools.pairwise(states):
        _round_trips(base, new)
    _round_trips(states[0], states[-1])


def test_a_delta_names_unchanged_parts_instead_of_writing_them(zhu2014: Path) -> None:
    mln = load_mln(zhu2014 / "affordance.mln")
    learner = CumulativeLearner.from_mln(mln, CONFIG)
    learner.learn(evidence=batches(zhu2014)[0])
    before = learner.knowledge
    learner.learn(evidence=batches(zhu2014)[1])
    delta = knowledge_delta(before, learner.knowledge)
    (objects,) = (d for d in delta["domains"] if d["name"] == "object")
    assert len(objects["append"]) == 5  # the step's new objects, not all objects seen
    assert knowledge_delta(learner.knowledge, learner.knowledge)["categories"] == []


def test_a_knowledge_base_reads_back_every_step_from_deltas_and_snapshots(
    tmp_path: Path, zhu2014: Path
) -> None:
    path = tmp_path / "robot.kb"
    mln = load_mln(zhu2014 / "affordance.mln")
    learner = CumulativeLearner.from_mln(mln, CONFIG)
    expected = [learner.knowledge]
    options = StoreOptions(snapshot_interval=3)
    with KnowledgeBase.create(path, mln, CONFIG, options=options) as kb:
        for batch in batches(zhu2014)[:5]:
            kb.learn(evidence=[batch])
            learner.learn(evidence=batch)
            expected.append(learner.knowledge)
        kb.undo(2)
        expected.append(expected[2])
    with sqlite3.connect(path) as connection:
        depths = [d for (d,) in connection.execute("SELECT depth FROM steps ORDER BY number")]
    assert depths == [0, 1, 2, 0, 1, 2, 0]
    for step in reversed(range(len(expected))):  # each read starts cold: a new connection
        with KnowledgeBase.open(path) as kb:
            assert kb.knowledge(step) == expected[step], step
