"""POST /query chooses the world assumption and returns the warnings, over real HTTP."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from mlncla.knowledge import LearnerConfig
from mlncla.service import ServerThread
from mlncla.store import KnowledgeBase
from mlncla.syntax import parse_mln
from tests.inference.test_assumptions import EVIDENCE, MODEL, _brute_force


@pytest.fixture
def client(tmp_path: Path) -> Iterator[httpx.Client]:
    path = tmp_path / "robot.kb"
    functional = MODEL.replace("Shape(object, shape)", "Shape(object, shape!)")
    KnowledgeBase.create(path, parse_mln(functional), LearnerConfig(query=("Aff",))).close()
    with ServerThread(path) as server, httpx.Client(base_url=server.url, timeout=60) as http:
        yield http


def test_closed_world_field_changes_the_answer(client: httpx.Client) -> None:
    block = client.post("/query", json={"evidence": EVIDENCE}).json()
    expected = _brute_force("functional")["Aff(Cup,Throw)"]
    assert block["marginals"]["Aff(Cup,Throw)"] == pytest.approx(expected, abs=1e-9)
    (warning,) = block["warnings"]
    assert "1 queried object (Cup) has no Shape atom; Shape is a functional block" in warning
    opened = client.post("/query", json={"evidence": EVIDENCE, "open_world": ["Shape"]}).json()
    assert opened["marginals"] == block["marginals"]  # a block is open already
    closed = client.post("/query", json={"evidence": EVIDENCE, "closed_world": ["Shape"]})
    # every value of a functional Shape false: the block has no true atom
    assert closed.status_code == 400
    assert "no value of argument 2 of Shape is true" in closed.json()["message"]
    knowledge = client.get("/knowledge").json()
    assert "Shape(object, shape!)" in knowledge["predicates"]


def test_closed_world_on_a_plain_predicate(client: httpx.Client) -> None:
    step = "Shape(object, shape)\n"  # the step takes the '!' away
    learned = client.post("/steps", json={"formulas": step})
    assert learned.status_code == 201
    assert learned.json()["declarations_changed"] == [
        "Shape(object, shape!) -> Shape(object, shape)"
    ]
    closed = client.post("/query", json={"evidence": EVIDENCE, "closed_world": ["Shape"]})
    answer = closed.json()
    assert answer["marginals"]["Aff(Cup,Throw)"] == pytest.approx(0.5, abs=1e-9)
    assert "Shape is closed world" in answer["warnings"][0]
    typo = client.post("/query", json={"evidence": EVIDENCE, "closed_world": ["Shap"]})
    assert typo.status_code == 400
    assert "did you mean 'Shape'" in typo.json()["message"]


def test_a_block_violating_step_is_refused(client: httpx.Client) -> None:
    before = client.get("/knowledge").json()
    bad = client.post(
        "/steps", json={"evidence": "Shape(Cup, Round)\nShape(Cup, Square)\nAff(Cup, Throw)"}
    )
    assert bad.status_code == 400
    assert "Shape(Cup,Round) and Shape(Cup,Square) are both true" in bad.json()["message"]
    assert client.get("/knowledge").json() == before
