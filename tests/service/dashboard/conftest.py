from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from mlncla.datasets import dataset_path
from mlncla.service import ServerThread, ServiceOptions
from mlncla.store import KnowledgeBase
from mlncla.syntax import load_mln, parse_database
from tests.store.steps import CONFIG, step_texts

STEPS = 8  # step 0 (the model), 6 learning steps, and an undo to step 5


def make_kb(path: Path) -> Path:
    """A knowledge base of 8 steps: init, 6 learning steps of 5 new objects each, and an
    undo to step 5 (which takes step 6 back)."""
    zhu2014 = dataset_path("zhu2014")
    with KnowledgeBase.create(path, load_mln(zhu2014 / "affordance.mln"), CONFIG) as kb:
        for name, text in step_texts(zhu2014, 1, 6)[0].items():
            kb.learn(evidence=[parse_database(text, path=name)], inputs={name: text})
        kb.undo(5)
    return path


@pytest.fixture(scope="module")
def eight_steps(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_kb(tmp_path_factory.mktemp("kb") / "robot.kb")


@pytest.fixture(scope="module")
def server(eight_steps: Path) -> Iterator[ServerThread]:
    with ServerThread(eight_steps, options=ServiceOptions(workers=1)) as running:
        yield running


TOKEN = "a-dashboard-test-token-0123456789"


@pytest.fixture(scope="module")
def guarded(eight_steps: Path) -> Iterator[ServerThread]:
    """The same knowledge base served with a token."""
    with ServerThread(eight_steps, options=ServiceOptions(workers=1, token=TOKEN)) as running:
        yield running
