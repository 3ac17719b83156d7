"""Typed answers: POST /steps is a StepResponse, /query answers carry their convergence
figures, an atom to explain may be spaced in any way, and a misspelt field or value in a
request gets a did-you-mean hint."""

from __future__ import annotations

from pathlib import Path

from mlncla.service.schemas import StepResponse
from tests.service.conftest import Service
from tests.store.steps import step_texts

SPELLINGS = [
    "HasAffordance(Mug,Grasp)",
    "HasAffordance(Mug, Grasp)",
    " HasAffordance( Mug ,Grasp ) ",
]
MUG = ["IsA(Mug, Container)", "HasVisualAttribute(Mug, Vert_cyl)"]


def test_typed_steps_convergence_spellings_and_hints(service: Service, zhu2014: Path) -> None:
    client = service.client
    (plan,) = step_texts(zhu2014, 1, 1)
    (text,) = plan.values()
    step = client.post("/steps", json={"evidence": text})
    assert step.status_code == 201, step.text
    body = step.json()
    StepResponse.model_validate(body)  # the documented shape
    assert (body["step"], body["base"], body["mode"]) == (1, 0, "weights")
    assert isinstance(body["known"]["constants"], dict) and body["wall_time"] > 0
    assert "formulas" not in body and body["formulas_kept"]
    schema = client.get("/openapi.json").json()
    response = schema["paths"]["/steps"]["post"]["responses"]["201"]
    assert response["content"]["application/json"]["schema"]["$ref"].endswith("/StepResponse")

    exact = client.post("/query", json={"evidence": MUG, "explain": SPELLINGS}).json()
    assert exact["convergence"] == {
        "exact_components": exact["convergence"]["exact_components"],
        "sampled_components": 0,
        "samples": 0,
        "chains": 0,
        "max_rhat": None,
        "min_effective_samples": None,
        "converged": True,
    }
    assert exact["convergence"]["exact_components"] > 0
    assert [e["atom"] for e in exact["explanations"]] == ["HasAffordance(Mug,Grasp)"] * 3
    assert {e["probability"] for e in exact["explanations"]} == {
        exact["marginals"]["HasAffordance(Mug,Grasp)"]
    }

    sampled = client.post("/query", json={"evidence": MUG, "method": "gibbs", "seed": 3}).json()[
        "convergence"
    ]
    assert sampled["sampled_components"] > 0 and sampled["samples"] > 0
    assert isinstance(sampled["max_rhat"], float) and sampled["min_effective_samples"] > 0
    assert sampled["converged"] is (sampled["max_rhat"] <= 1.1)

    for payload, hint in [
        ({"evidence": MUG, "methd": "exact"}, "methd: did you mean 'method'?"),
        ({"evidence": MUG, "method": "mc-sat"}, "method: did you mean 'mcsat'?"),
        ({"evidnce": MUG}, "evidnce: did you mean 'evidence'?"),
    ]:
        refused = client.post("/query", json=payload)
        assert refused.status_code == 422
        assert refused.json()["hint"].startswith(hint), refused.json()
    history = client.get("/history", params={"report": "ful"})
    assert history.status_code == 422
    assert history.json()["hint"].startswith("query.report: did you mean 'full'?")
