"""Values that were HTTP 500s (a lone surrogate, a negative seed, integers SQLite cannot
hold) and bodies that were slow to refuse: each is a 4xx JSON error saying what is wrong."""

from __future__ import annotations

import json

import pytest

from mlncla.service.decode import RequestSchemaError, decode_body
from mlncla.service.schemas import LearnRequest, QueryRequest
from tests.service.conftest import Service
from tests.service.test_http import _files

HUGE = 10**30


def _raw(service: Service, path: str, text: str) -> tuple[int, dict[str, object]]:
    """POST a body written by hand (a lone surrogate cannot be encoded by a JSON library)."""
    response = service.client.post(
        path, content=text.encode(), headers={"content-type": "application/json"}
    )
    return response.status_code, response.json()


def test_a_lone_surrogate_is_a_positioned_error(service: Service) -> None:
    before = _files(service.kb)
    for path in ("/query", "/steps"):
        status, body = _raw(
            service, path, r'{"evidence": ["IsA(Cup, Container)", "IsA(\ud800,Cup)"]}'
        )
        assert status == 400, body
        assert body["error"] == "ServiceInputError"
        assert body["text"].startswith(r"evidence.db:2:5: a lone surrogate '\ud800' is not text")
        assert body["excerpt"] == "    IsA(\\ud800,Cup)\n        ^~~~~~"
        status, body = _raw(service, path, r'{"evidence": "IsA(Cup, Container)\nIsA(\udfff, Cup)"}')
        assert (status, body["line"], body["column"]) == (400, 2, 5)
    status, body = _raw(service, "/steps", r'{"formulas": "P(object)\n1 P(\ud83d)"}')
    assert (status, body["file"], body["line"]) == (400, "formulas.mln", 2)
    status, body = _raw(service, "/query", r'{"evidence": [], "evidence_name": "a\ud800.db"}')
    assert status == 422
    assert body["message"] == (
        "the request does not match the schema: body.evidence_name: Value error, "
        r"'a\\ud800.db' holds a lone surrogate, which is not text"
    )
    status, body = _raw(service, "/query", r'{"evidence": [], "explain": ["P(\ud800)"]}')
    assert status == 422 and "body.explain.0: Value error" in str(body["message"])
    status, _ = _raw(service, "/query", r'{"evidence": ["IsA(\ud83d\ude00, Cup)"]}')  # a pair
    assert status != 500
    assert _files(service.kb) == before


@pytest.mark.parametrize(
    ("seed", "message"),
    [
        (-1, "body.seed: Input should be greater than or equal to 0"),
        (HUGE, "body.seed: Input should be less than or equal to 18446744073709551615"),
    ],
)
def test_a_seed_out_of_range(service: Service, seed: int, message: str) -> None:
    body = {"evidence": ["IsA(Cup, Container)"], "method": "mcsat", "seed": seed}
    response = service.client.post("/query", json=body)
    assert response.status_code == 422
    assert response.json()["message"] == "the request does not match the schema: " + message


def test_integers_too_large_to_be_steps(service: Service) -> None:
    before = _files(service.kb)
    bodies = {
        "/steps": {"evidence": ["IsA(Cup, Container)"], "base": HUGE},
        "/undo": {"to": HUGE},
    }
    for path, body in bodies.items():
        response = service.client.post(path, json=body)
        assert response.status_code == 422, path
        assert (
            "Input should be less than or equal to 9223372036854775807"
            in (response.json()["message"])
        )
    response = service.client.post("/undo", json={"to": 0, "base": HUGE})
    assert response.status_code == 422
    for path, params in [
        ("/history", {"offset": HUGE}),
        ("/knowledge", {"step": HUGE}),
        ("/export", {"step": HUGE}),
        ("/knowledge/categories/1/triplets", {"step": HUGE}),
        ("/knowledge/categories/1/triplets", {"offset": HUGE}),
    ]:
        response = service.client.get(path, params=params)
        assert response.status_code == 422, (path, params, response.text)
        assert "less than or equal to 9223372036854775807" in response.json()["message"]
    assert service.client.get(f"/knowledge/categories/{HUGE}/triplets").status_code == 404
    assert service.client.get("/knowledge", params={"step": 2**63 - 1}).status_code == 404
    assert _files(service.kb) == before


def test_decoding_lists_at_most_the_first_problems() -> None:
    with pytest.raises(RequestSchemaError) as raised:
        decode_body(QueryRequest, json.dumps({"evidence": [None] * 100_000}).encode())
    message = raised.value.message
    assert message.count("Input should be a valid string") == 5
    assert message.endswith("; and more (only the first are listed)")
    many = {f"field{i}": "x" for i in range(10_000)}
    with pytest.raises(RequestSchemaError, match=r"body\.field0: Extra inputs are not permitted"):
        decode_body(LearnRequest, json.dumps(many).encode())
    cases = {
        b"": "body: Input should be a JSON object, got nothing",
        b"[1, 2]": "body: Input should be a JSON object, got an array",
        b'"IsA(Cup, Container)"': "body: Input should be a JSON object, got a string",
        b'{"evidence": [': "body: not valid JSON: Expecting value: line 1 column 15 (char 14)",
        b"[" * 100_000: "body: more than 64 lists and objects (lists hold strings",
        b'{"evidence": [' + b"[]," * 65 + b"[]]}": "body: more than 64 lists and objects",
        b'{"evidence": ['
        + b", ".join([b"1"] * 20)
        + b"]}": "body: more numbers than the request has",
        b'{"evidence": ["x"], "seed": 1' + b"0" * 5000 + b"}": "body: not valid JSON: Exceeds",
        b'{"evidence": "\xff"}': "body: not valid JSON:",
        b'{"evidence": [["IsA(Cup)"]]}': "body.evidence.0: Input should be a valid string",
    }
    brackets = json.dumps({"evidence": ["[{" * 100] * 10}).encode()  # in strings: fine
    assert len(decode_body(QueryRequest, brackets).evidence) == 10
    for body, problem in cases.items():
        with pytest.raises(RequestSchemaError) as raised:
            decode_body(QueryRequest, body)
        assert raised.value.message.startswith(
            "the request does not match the schema: " + problem
        ), (body[:40], raised.value.message)
        assert raised.value.hint == "see the request schemas at /docs"


def test_a_damaged_knowledge_base_is_a_server_error_not_the_clients() -> None:
    from mlncla.service.errors import status_of
    from mlncla.store import KnowledgeBaseDamagedError

    assert status_of(KnowledgeBaseDamagedError("robot.kb is damaged: step 3")) == 500
