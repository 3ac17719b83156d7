"""A step trains on its own atoms only: what reaches the trainer, and a cheat it catches.

``test_a_step_never_reads_or_keeps_earlier_steps_data`` (test_training_modes.py) checks
that no earlier step's database is read or referenced; a learner that *copies* every
step's atoms and retrains on all of them passes it. Here the trainer itself is watched:
every call to it during a step must receive atoms of that step only.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pytest

from mlncla.knowledge import CumulativeLearner, LearnerConfig
from mlncla.knowledge import learner as learner_module
from mlncla.model import Database
from mlncla.model.mln import MLN
from mlncla.syntax import load_mln
from tests.knowledge.test_learner import QUERY, batches


class _RetrainsOnEverything(CumulativeLearner):
    """Batch retraining dressed as a cumulative learner: keeps a copy of every step's
    atoms and trains each step on all of them."""

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.seen: list[Database] = []

    def learn(
        self, mln: MLN | None = None, evidence: Database | Sequence[Database] | None = None
    ) -> Any:
        databases = [evidence] if isinstance(evidence, Database) else list(evidence or ())
        self.seen += [Database(tuple(db.literals)) for db in databases]  # copies
        return super().learn(mln, list(self.seen))


def _check_trains_on_each_step_alone(
    learner: CumulativeLearner, steps: Sequence[Database], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every call to the weight learner during a step gets no atom that is not one of the
    step's own (counted with multiplicity), and every step trains something."""
    received: list[Counter[Any]] = []
    original = learner_module.learn_weights

    def recording(mln: MLN, databases: Sequence[Database], **options: Any) -> Any:
        received.append(Counter(lit for db in databases for lit in db.literals))
        return original(mln, databases, **options)

    with monkeypatch.context() as patch:
        patch.setattr(learner_module, "learn_weights", recording)
        for k, step in enumerate(steps, start=1):
            received.clear()
            report = learner.learn(evidence=step)
            assert report.mode == "weights" and received, f"step {k} trained nothing"
            own = Counter(step.literals)
            for atoms in received:
                foreign = atoms - own
                assert not foreign, f"step {k} trained on {sum(foreign.values())} other atoms"


@pytest.mark.parametrize("strategy", ["naive", "laplace", "online"])
def test_a_step_trains_on_its_own_atoms_only(
    zhu2014: Path, strategy: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    mln = load_mln(zhu2014 / "affordance.mln")
    learner = CumulativeLearner.from_mln(mln, LearnerConfig(strategy=strategy, query=QUERY))
    _check_trains_on_each_step_alone(learner, batches(zhu2014)[:3], monkeypatch)


def test_the_check_catches_a_learner_that_retrains_on_past_data(
    zhu2014: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    mln = load_mln(zhu2014 / "affordance.mln")
    config = LearnerConfig(strategy="naive", query=QUERY)
    cheat = _RetrainsOnEverything.from_mln(mln, config)
    assert isinstance(cheat, _RetrainsOnEverything)
    steps = batches(zhu2014)[:2]
    with pytest.raises(AssertionError, match=r"^step 2 trained on \d+ other atoms"):
        _check_trains_on_each_step_alone(cheat, steps, monkeypatch)
    # what it trained on in step 2 was both steps' atoms: the cheat is what it claims
    assert Counter(lit for db in cheat.seen for lit in db.literals) == Counter(
        [*steps[0].literals, *steps[1].literals]
    )
