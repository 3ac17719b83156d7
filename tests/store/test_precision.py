"""The precision the laplace strategy keeps, stored next to each triplet."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mlncla.cli import main
from mlncla.knowledge import CumulativeLearner, LearnerConfig
from mlncla.store import KnowledgeBase, knowledge_from_json, knowledge_to_json
from mlncla.syntax import load_mln
from tests.knowledge.test_learner import batches

LAPLACE = LearnerConfig(strategy="laplace", query=("HasAffordance",))


def test_precisions_survive_the_store_exactly(tmp_path: Path, zhu2014: Path) -> None:
    path = tmp_path / "robot.kb"
    with KnowledgeBase.create(path, load_mln(zhu2014 / "affordance.mln"), LAPLACE) as kb:
        for db in batches(zhu2014)[:2]:
            kb.learn(evidence=[db])
        stored = kb.knowledge()
    with KnowledgeBase.open(path) as kb:
        assert kb.config == LAPLACE and kb.config.training_mode == "joint"
        again = kb.knowledge()
    assert again == stored
    precisions = [t.precision for c in again.categories for t in c.triplets.values()]
    assert all(p is not None and p >= 0.25 for p in precisions)  # at least the prior's 1/2^2
    assert any(p is not None and p > 0.25 for p in precisions)


def test_triplets_without_a_precision_keep_the_four_entry_form(zhu2014: Path) -> None:
    learner = CumulativeLearner.from_mln(
        load_mln(zhu2014 / "affordance.mln"), LearnerConfig(query=("HasAffordance",))
    )
    learner.learn(evidence=batches(zhu2014)[0])
    data = knowledge_to_json(learner.knowledge)
    assert {len(t) for c in data["categories"] for t in c["triplets"]} == {4}
    # a file written before precisions existed reads as before, with no precision
    again = knowledge_from_json(json.loads(json.dumps(data)))
    assert again == learner.knowledge
    assert all(t.precision is None for c in again.categories for t in c.triplets.values())


def test_a_full_precision_matrix_survives_the_store_exactly(zhu2014: Path) -> None:
    config = LearnerConfig(strategy="laplace-full", query=("HasAffordance",))
    learner = CumulativeLearner.from_mln(load_mln(zhu2014 / "affordance.mln"), config)
    learner.learn(evidence=batches(zhu2014)[0])
    assert all(c.precision_matrix is not None for c in learner.knowledge.categories)
    again = knowledge_from_json(json.loads(json.dumps(knowledge_to_json(learner.knowledge))))
    assert again == learner.knowledge


def test_kb_init_takes_a_training_mode_and_show_says_it(
    tmp_path: Path, zhu2014: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "robot.kb"
    model = str(zhu2014 / "affordance.mln")
    arguments = ["kb", "init", str(path), "--mln", model, "--query", "HasAffordance"]
    assert main([*arguments, "--strategy", "naive", "--training", "joint"]) == 0
    assert "strategy naive" in capsys.readouterr().out
    with KnowledgeBase.open(path) as kb:
        assert kb.config.training == "joint" and kb.config.training_mode == "joint"
    assert main(["kb", "show", str(path)]) == 0
    assert "training joint" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main([*arguments, "--training", "jointly"])
    assert "invalid choice: 'jointly'" in capsys.readouterr().err
