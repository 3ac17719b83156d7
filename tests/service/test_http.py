"""The service over real HTTP: a uvicorn server on loopback, an httpx client."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from mlncla.cli import main
from mlncla.grounding import GroundingOptions
from mlncla.knowledge.report import StepReport
from mlncla.service import app as app_module
from mlncla.service import compute as compute_module
from mlncla.service import pool as pool_module
from mlncla.service import worker as worker_module
from mlncla.service.schemas import HistoryPage, QueryRequest, StepResponse
from mlncla.service.worker import QueryTask
from mlncla.store import KnowledgeBase
from mlncla.syntax import load_database
from tests.service.conftest import Service
from tests.store.steps import objects_of, step_texts


def _files(path: Path) -> dict[str, bytes]:
    """The KB and its write-ahead log (the -shm index changes on reads, by design)."""
    return {
        p.name: p.read_bytes() for p in path.parent.glob(path.name + "*") if "-shm" not in p.name
    }


def _steps(zhu2014: Path, count: int = 2) -> list[str]:
    return list(step_texts(zhu2014, 1, count)[0].values())


def test_health_and_docs(service: Service) -> None:
    health = service.client.get("/health").json()
    assert health["status"] == "ok" and health["step"] == 0
    assert health["knowledge_base"] == str(service.kb)
    assert service.client.get("/docs").status_code == 200
    paths = service.client.get("/openapi.json").json()["paths"]
    assert {"/steps", "/query", "/knowledge", "/history", "/undo", "/export", "/health"} <= set(
        paths
    )


def test_learn_query_undo(service: Service, zhu2014: Path) -> None:
    first, second = _steps(zhu2014)
    response = service.client.post("/steps", json={"evidence": first.splitlines()})
    assert response.status_code == 201, response.text
    report = response.json()
    assert (report["step"], report["base"], report["mode"]) == (1, 0, "weights")
    assert report["categories_touched"] == [1, 2, 3, 4]
    assert "formulas" not in report and sum(report["formulas_kept"].values()) > 0
    full = service.client.post("/steps", params={"report": "full"}, json={"evidence": second})
    assert full.json()["step"] == 2
    assert full.json()["formulas"] and all("weight_after" in r for r in full.json()["formulas"])

    test = (zhu2014 / "test.db").read_text()
    answer = service.client.post(
        "/query", json={"evidence": test, "explain": ["HasAffordance(Bowl, Grasp)"]}
    ).json()
    assert answer["step"] == 2 and answer["exact"] is True
    assert len(answer["marginals"]) == 330  # 22 test objects x 15 affordances
    with KnowledgeBase.open(service.kb) as kb:  # the same numbers as the library's
        expected = kb.learner().query([load_database(zhu2014 / "test.db")]).marginals()
    assert answer["marginals"] == expected
    (explanation,) = answer["explanations"]
    assert explanation["atom"] == "HasAffordance(Bowl,Grasp)"
    assert explanation["probability"] == expected["HasAffordance(Bowl,Grasp)"]
    assert explanation["text"].startswith("HasAffordance(Bowl,Grasp): P = ")

    undone = service.client.post("/undo", json={"to": 1})
    assert undone.status_code == 201 and undone.json() == {"step": 3, "to": 1}
    again = service.client.post("/query", json={"evidence": test}).json()
    assert again["step"] == 3 and again["marginals"] != answer["marginals"]
    assert again["cached"] is False
    cached = service.client.post("/query", json={"evidence": test}).json()
    assert cached["cached"] is True and cached["marginals"] == again["marginals"]
    history = service.client.get("/history").json()
    assert history["last"] == 3
    assert [(s["kind"], s["base"]) for s in history["steps"]] == [
        ("init", None),
        ("learn", 0),
        ("learn", 1),
        ("undo", 2),
    ]
    assert list(history["steps"][1]["inputs"]) == ["evidence.db"]
    # each kind's report typed: a learning step's as POST /steps answered it
    assert history["steps"][0]["report"].keys() == {"templates"}
    assert history["steps"][1]["report"] == report
    assert history["steps"][3]["report"] == {"to": 1}
    page = service.client.get("/history", params={"offset": 2, "limit": 1}).json()
    assert [s["number"] for s in page["steps"]] == [2]
    assert "formulas" not in page["steps"][0]["report"]
    page = service.client.get("/history", params={"offset": 2, "report": "full"}).json()
    assert page["steps"][0]["report"] == full.json()


def test_the_step_schema_holds_every_field_of_a_step_report() -> None:
    # a field of the report missing from the schema would be dropped from every answer
    reported = set(StepReport.__dataclass_fields__)
    answered = set(StepResponse.model_fields)
    assert reported <= answered and answered - reported == {"formulas_kept"}
    schema = HistoryPage.model_json_schema()
    assert {"InitReport", "StepResponse", "UndoReport"} <= set(schema["$defs"])


def test_knowledge_and_export(service: Service, zhu2014: Path) -> None:
    service.client.post("/steps", json={"evidence": _steps(zhu2014, 1)[0]})
    knowledge = service.client.get("/knowledge").json()
    assert knowledge["step"] == 1 and knowledge["strategy"] == "balanced"
    assert objects_of(_steps(zhu2014, 1)[0]) <= set(knowledge["domains"]["object"])
    assert [c["index"] for c in knowledge["categories"]] == [1, 2, 3, 4]
    category = knowledge["categories"][0]
    page = service.client.get(
        "/knowledge/categories/1/triplets", params={"offset": 10, "limit": 5}
    ).json()
    assert page["total"] == category["triplets"] and page["offset"] == 10
    assert len(page["triplets"]) == 5
    assert {"formula", "weight", "count"} == set(page["triplets"][0])
    missing = service.client.get("/knowledge/categories/9/triplets")
    assert missing.status_code == 404
    assert missing.json()["message"] == "no knowledge category 9 at step 1"
    exported = service.client.get("/export")
    assert exported.headers["content-type"].startswith("text/plain")
    out = service.kb.parent / "exported.mln"
    assert main(["kb", "export", str(service.kb), "-o", str(out)]) == 0
    assert exported.text == out.read_text()
    assert service.client.get("/export", params={"format": "json"}).json()["format"] == 1
    old = service.client.get("/knowledge", params={"step": 0}).json()
    assert old["step"] == 0


def test_a_malformed_step_is_rejected_with_its_position_and_changes_nothing(
    service: Service, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = _files(service.kb)
    cases = {
        "malformed.db": "IsA(Cat, Animal)\nIsA(Dog, Animal\n",
        "undeclared.db": "IsA(Cat, Animal)\nHasColour(Cat, Black)\n",
    }
    for name, text in cases.items():
        path = tmp_path / name
        path.write_text(text)
        capsys.readouterr()
        assert main(["kb", "learn", str(service.kb), "--db", str(path)]) == 1
        cli = capsys.readouterr().err.removeprefix("error: ").rstrip("\n")
        response = service.client.post(
            "/steps", json={"evidence": text, "evidence_name": str(path)}
        )
        assert response.status_code == 400
        body = response.json()
        assert body["text"] == cli
        assert (body["file"], body["line"]) == (str(path), 2)
        assert body["column"] >= 1 and body["hint"]
    body = service.client.post("/steps", json={"evidence": cases["undeclared.db"]}).json()
    assert body["error"] == "UndeclaredPredicateError"
    assert body["text"].startswith("evidence.db:2:1: predicate 'HasColour' is not declared")
    assert "HasColour(Cat, Black)" in body["excerpt"]
    listed = service.client.post(
        "/steps", json={"evidence": ["IsA(Cat, Animal)", "HasColour(Cat, Black)"]}
    ).json()
    assert listed["text"] == body["text"]
    formulas = service.client.post(
        "/steps", json={"formulas": "HasColour(object, colour)\n1.0 HasColour(o, +c) => Nope(o)\n"}
    ).json()
    assert formulas["file"] == "formulas.mln" and formulas["line"] == 2
    assert service.client.get("/health").json()["step"] == 0
    assert _files(service.kb) == before


def test_requests_the_service_refuses(small_service: Service) -> None:
    client = small_service.client
    include = client.post("/steps", json={"formulas": 'P(object)\n  #include "/etc/passwd"\n'})
    assert include.status_code == 400
    assert include.json()["text"].startswith(
        "formulas.mln:2:3: #include is not allowed in formulas sent to the service"
    )
    empty = client.post("/steps", json={})
    assert empty.status_code == 400
    assert empty.json()["message"] == "a learning step needs evidence, formulas or both"
    typo = client.post("/query", json={"evidense": "IsA(Cup, Container)"})
    assert typo.status_code == 422
    assert "body.evidense: Extra inputs are not permitted" in typo.json()["message"]
    huge = client.post("/steps", json={"evidence": ["IsA(Cup, Container)"] * 200})
    assert huge.status_code == 413
    assert huge.json()["error"] == "RequestTooLargeError"
    assert "more than the limit of 2,000" in huge.json()["message"]
    bad_undo = client.post("/undo", json={"to": 7})
    assert bad_undo.status_code == 404
    assert bad_undo.json()["message"] == "no step 7 to undo to (steps 0..0)"
    newline = client.post("/query", json={"evidence": ["IsA(Cup,\nContainer)"]})
    assert newline.status_code == 400 and newline.json()["line"] == 1
    bad_explain = client.post(
        "/query", json={"evidence": ["IsA(Cup, Container)"], "explain": ["IsA(Cup,Container)"]}
    )
    assert bad_explain.status_code == 400
    assert bad_explain.json()["error"] == "NotQueriedError"  # an InferenceError
    unknown = client.post("/query", json={"evidence": ["IsA(Cup, Container)"], "query": ["Nope"]})
    assert unknown.status_code == 400, unknown.text
    assert client.get("/health").json()["step"] == 0


def test_a_pinned_base_that_was_overtaken_is_a_conflict(service: Service, zhu2014: Path) -> None:
    first, second = _steps(zhu2014)
    assert service.client.post("/steps", json={"evidence": first, "base": 0}).status_code == 201
    stale = service.client.post("/steps", json={"evidence": second, "base": 0})
    assert stale.status_code == 409
    assert stale.json()["error"] == "StepConflictError"
    assert service.client.post("/undo", json={"to": 0, "base": 0}).status_code == 409
    assert service.client.get("/health").json()["step"] == 1


def test_concurrent_clients_lose_no_step(service: Service, zhu2014: Path) -> None:
    plans = step_texts(zhu2014, 4, 2)
    statuses: list[int] = []

    def client(plan: dict[str, str]) -> None:
        for name, text in plan.items():
            response = service.client.post("/steps", json={"evidence": text, "evidence_name": name})
            statuses.append(response.status_code)
            service.client.post("/query", json={"evidence": ["IsA(Mug, Container)"]})

    threads = [threading.Thread(target=client, args=(plan,)) for plan in plans]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=120)
    assert statuses == [201] * 8
    history = service.client.get("/history").json()["steps"]
    assert sorted(n for s in history[1:] for n in s["inputs"]) == sorted(
        n for plan in plans for n in plan
    )
    known = set(service.client.get("/knowledge").json()["domains"]["object"])
    for plan in plans:
        for text in plan.values():
            assert objects_of(text) <= known


def test_steps_written_by_another_process_are_served(
    service: Service, zhu2014: Path, tmp_path: Path
) -> None:
    step = tmp_path / "cli-step.db"
    step.write_text(_steps(zhu2014, 1)[0])
    assert main(["kb", "learn", str(service.kb), "--db", str(step)]) == 0
    assert service.client.get("/health").json()["step"] == 1
    second = service.client.post("/steps", json={"evidence": _steps(zhu2014, 2)[1]}).json()
    assert (second["step"], second["base"]) == (2, 1)
    history = service.client.get("/history").json()["steps"]
    assert [list(s["inputs"]) for s in history[1:]] == [[str(step)], ["evidence.db"]]


def test_a_step_with_new_formulas(service: Service) -> None:
    formulas = (
        "colour = {Black, White}\n"
        "HasColour(object, colour)\n"
        "HasColour(o, +c) => HasAffordance(o, +a)\n"
    )
    response = service.client.post(
        "/steps",
        json={
            "formulas": formulas,
            "evidence": ["HasColour(Cat, Black)", "IsA(Cat, Animal)", "HasAffordance(Cat, Feed)"],
        },
    )
    assert response.status_code == 201, response.text
    report = response.json()
    assert report["unknown"]["predicates"] == ["HasColour"]
    assert report["categories_created"] == [6]
    knowledge = service.client.get("/knowledge").json()
    assert "HasColour(object, colour)" in knowledge["predicates"]
    assert knowledge["domains"]["colour"] == ["Black", "White"]
    history = service.client.get("/history").json()["steps"]
    assert sorted(history[1]["inputs"]) == ["evidence.db", "formulas.mln"]


def test_bodies_that_are_not_json_or_too_large_while_streaming(small_service: Service) -> None:
    client = small_service.client
    broken = client.post(
        "/query", content=b'{"evidence": [', headers={"content-type": "application/json"}
    )
    assert broken.status_code == 422
    assert broken.json()["message"].startswith("the request does not match the schema: body")

    def chunks() -> Iterator[bytes]:  # no Content-Length: the limit is counted as it streams
        yield b'{"evidence": ['
        for _ in range(300):
            yield b'"IsA(Cup, Container)", '
        yield b'"IsA(Cup, Container)"]}'

    streamed = client.post("/steps", content=chunks(), headers={"content-type": "application/json"})
    assert streamed.status_code == 413
    assert streamed.json()["error"] == "RequestTooLargeError"
    assert client.get("/health").json()["step"] == 0


def test_an_internal_error_is_a_json_500(
    service: Service, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    def broken(*args: object) -> None:
        raise RuntimeError("injected bug")

    monkeypatch.setattr(app_module, "format_formula", broken)  # used by the server itself
    response = service.client.get("/knowledge")
    assert response.status_code == 500
    body = response.json()
    assert body["error"] == "InternalError"
    assert body["message"] == "internal error: RuntimeError: injected bug"
    assert "GET /history" in body["hint"]


def test_a_bug_in_a_worker_is_a_json_500_with_its_traceback_logged(
    service: Service, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    def broken(*args: object) -> None:
        raise RuntimeError("injected bug")

    # A worker's reply to a bug, computed here (a worker is another process).
    monkeypatch.setattr(compute_module, "explain", broken)
    with KnowledgeBase.open(service.kb) as kb:
        state = worker_module._State(kb)
        request = QueryRequest(evidence=["IsA(Cup, Container)"], explain=["HasAffordance(Cup,Sit)"])
        reply = worker_module.run_task(state, QueryTask(0, request, GroundingOptions()))
    assert reply[:2] == ("internal", "RuntimeError: injected bug")
    assert "Traceback" in reply[2] and "injected bug" in reply[2]

    async def replying(*args: object, **kwargs: object) -> object:
        raise pool_module.WorkerInternalError(reply[1])

    monkeypatch.setattr(pool_module.WorkerPool, "run", replying)
    response = service.client.post("/query", json={"evidence": ["IsA(Cup, Container)"]})
    assert response.status_code == 500
    body = response.json()
    assert body["error"] == "InternalError"
    assert body["message"] == "internal error: RuntimeError: injected bug"


def test_the_same_question_asked_at_once_is_computed_once(service: Service, zhu2014: Path) -> None:
    body = {"evidence": (zhu2014 / "test.db").read_text()}
    answers: list[dict[str, object]] = []
    barrier = threading.Barrier(4)

    def ask() -> None:
        barrier.wait()
        answers.append(service.client.post("/query", json=body).json())

    threads = [threading.Thread(target=ask) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=60)
    assert sorted(a["cached"] for a in answers) == [False, True, True, True]
    assert len({str(a["marginals"]) for a in answers}) == 1
