from __future__ import annotations

from mlncla.knowledge import CumulativeLearner, LearnerConfig
from mlncla.syntax import parse_database, parse_mln

MODEL = """colour = {Red, Green}
HasColour(object, colour)
Ripe(object)
HasColour(o, +c) => Ripe(o)
"""
DB = "HasColour(A, Red)\nRipe(A)\nHasColour(B, Green)\nHasColour(C, Red)\nRipe(C)\n"


def test_a_step_with_nothing_unknown_learns_structure() -> None:
    config = LearnerConfig(query=("Ripe",), structure_min_atoms=5)
    learner = CumulativeLearner.from_mln(parse_mln(MODEL), config)
    first = learner.learn(evidence=parse_database(DB))
    assert first.mode == "weights"
    second = learner.learn(evidence=parse_database(DB))
    assert second.mode == "structure"
    assert second.known_fraction == 1.0
    assert set(second.methods.values()) == {"structure"}
    assert second.categories_touched


def test_structure_learning_can_be_disabled() -> None:
    config = LearnerConfig(query=("Ripe",), structure_threshold=None)
    learner = CumulativeLearner.from_mln(parse_mln(MODEL), config)
    learner.learn(evidence=parse_database(DB))
    assert learner.learn(evidence=parse_database(DB)).mode == "weights"


def test_a_step_too_small_to_support_a_clause_learns_weights_only() -> None:
    # One re-observed object (5 atoms here) is below the default minimum evidence.
    learner = CumulativeLearner.from_mln(parse_mln(MODEL), LearnerConfig(query=("Ripe",)))
    learner.learn(evidence=parse_database(DB))
    report = learner.learn(evidence=parse_database(DB))
    assert report.known_fraction == 1.0
    assert report.mode == "weights" and report.clauses_added == ()
