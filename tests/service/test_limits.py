"""Time limits, cancellation and big bodies over real HTTP: no request starves the rest.

A *heavy* query asks about many new objects of which only the size is observed: every
other property is open, so each object is a large component sampled by MC-SAT (seconds
per object). A *small* query gives one object's full evidence (an exact answer in
milliseconds), renamed each time so that it is never answered from the cache.
"""

from __future__ import annotations

import os
import signal
import socket
import statistics
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import pytest

from mlncla.service import ServerThread, ServiceOptions
from tests.service.conftest import Service, _serve
from tests.service.test_http import _files
from tests.store.steps import step_texts

HEAVY = {"evidence": [f"HasSize(Crate{i}, D2)" for i in range(60)]}
serving = contextmanager(_serve)
# latency bounds: measured on an otherwise idle machine
pytestmark = pytest.mark.timing
WRONG_TYPED = b'{"evidence": [' + b",".join([b"1"] * (2 * 2**20 - 10)) + b"]}"  # 4 MiB


def _small(zhu2014: Path, number: int) -> dict[str, object]:
    lines = [line for line in (zhu2014 / "test.db").read_text().splitlines() if "(Bowl," in line]
    return {"evidence": [line.replace("(Bowl,", f"(Probe{number},") for line in lines]}


@pytest.fixture
def pooled(kb_file: Path) -> Iterator[Service]:
    yield from _serve(kb_file, ServiceOptions(workers=2))


class _HealthProbe(threading.Thread):
    """GET /health every 20 ms until stopped; the latencies seen."""

    def __init__(self, url: str) -> None:
        super().__init__(daemon=True)
        self.url = url
        self.latencies: list[float] = []
        self.statuses: set[int] = set()
        self.done = threading.Event()

    def run(self) -> None:
        with httpx.Client(base_url=self.url, timeout=10) as client:
            while not self.done.is_set():
                started = time.perf_counter()
                self.statuses.add(client.get("/health").status_code)
                self.latencies.append(time.perf_counter() - started)
                time.sleep(0.02)

    def p99(self) -> float:
        ordered = sorted(self.latencies)
        return ordered[min(len(ordered) - 1, round(0.99 * (len(ordered) - 1)))]


def test_a_query_past_its_time_limit_is_stopped_and_starves_no_one(
    pooled: Service, zhu2014: Path
) -> None:
    client = pooled.client
    normal = []
    for number in range(3):  # the small query's normal latency, the machine as it is
        started = time.perf_counter()
        answer = client.post("/query", json=_small(zhu2014, number))
        normal.append(time.perf_counter() - started)
        assert answer.status_code == 200 and answer.json()["exact"] is True
    baseline = statistics.median(normal)

    heavy: list[httpx.Response] = []
    runner = threading.Thread(
        target=lambda: heavy.append(client.post("/query", json={**HEAVY, "timeout": 3}))
    )
    probe = _HealthProbe(pooled.url)
    probe.start()
    runner.start()
    time.sleep(0.3)  # the heavy query is computing
    latencies = []
    for number in range(100, 120):
        started = time.perf_counter()
        answer = client.post("/query", json=_small(zhu2014, number))
        latencies.append(time.perf_counter() - started)
        assert answer.status_code == 200 and answer.json()["cached"] is False
    assert runner.is_alive(), "the heavy query finished before the small ones did"
    started = time.perf_counter()
    refused = client.post(
        "/query", content=WRONG_TYPED, headers={"content-type": "application/json"}
    )
    wrong_typed = time.perf_counter() - started
    runner.join(timeout=30)
    probe.done.set()
    probe.join(timeout=10)

    assert max(latencies) <= baseline + 1.0, (baseline, latencies)
    assert refused.status_code == 422 and wrong_typed <= 1.0, (refused.text[:200], wrong_typed)
    assert "body: more numbers than the request has fields" in refused.json()["message"]
    assert probe.statuses == {200} and len(probe.latencies) >= 20
    assert probe.p99() <= 0.1, sorted(probe.latencies)[-5:]
    (response,) = heavy
    assert response.status_code == 504
    body = response.json()
    assert body["error"] == "TimeLimitError"
    assert body["message"] == (
        "the query did not finish within its time limit of 3 s and was stopped"
    )
    assert '"timeout": SECONDS' in body["hint"] and "--query-timeout" in body["hint"]
    # The stopped worker was replaced: both answer again.
    answers = [client.post("/query", json=_small(zhu2014, n)) for n in (200, 201, 202)]
    assert all(a.status_code == 200 for a in answers)


def test_a_disconnected_client_frees_its_worker_within_a_second(
    kb_file: Path, zhu2014: Path
) -> None:
    with serving(kb_file, ServiceOptions(workers=1)) as service:
        body = httpx.Request("POST", service.url + "/query", json=HEAVY).content
        host, port = service.url.removeprefix("http://").split(":")
        raw = socket.create_connection((host, int(port)))
        head = (
            f"POST /query HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(body)}\r\n\r\n"
        )
        raw.sendall(head.encode() + body)
        time.sleep(0.5)  # the only worker is computing the heavy query
        raw.close()
        gone = time.perf_counter()
        answer = service.client.post("/query", json=_small(zhu2014, 1))
        waited = time.perf_counter() - gone
        assert answer.status_code == 200
        # Its own computation (~tens of ms) included: the heavy one did not finish.
        assert waited <= 1.0 + answer.json()["wall_time"], waited


def test_a_step_past_its_time_limit_stores_nothing(pooled: Service, zhu2014: Path) -> None:
    # 480 new objects: about 1 s of learning on a quiet machine, far past the limit
    big = "".join(plan.popitem()[1] for plan in step_texts(zhu2014, 12, 1, size=40))
    before = _files(pooled.kb)
    history = pooled.client.get("/history").json()
    response = pooled.client.post("/steps", json={"evidence": big, "timeout": 0.1})
    assert response.status_code == 504, response.text
    body = response.json()
    assert body["message"] == (
        "the learning step did not finish within its time limit of 0.1 s and was stopped; "
        "nothing was stored"
    )
    assert "--step-timeout" in body["hint"]
    assert _files(pooled.kb) == before
    assert pooled.client.get("/history").json() == history
    small = step_texts(zhu2014, 1, 1)[0].popitem()[1]
    assert pooled.client.post("/steps", json={"evidence": small}).json()["step"] == 1


def test_a_timeout_above_the_servers_maximum_is_refused(kb_file: Path) -> None:
    with serving(kb_file, ServiceOptions(workers=1, max_timeout=60)) as service:
        response = service.client.post(
            "/query", json={"evidence": ["IsA(Cup, Container)"], "timeout": 61}
        )
        assert response.status_code == 400
        body = response.json()
        assert body["message"] == "timeout 61 s is more than this server allows (60 s)"
        assert "--max-timeout" in body["hint"]
        zero = service.client.post("/query", json={"evidence": [], "timeout": 0})
        assert zero.status_code == 422
        assert "body.timeout: Input should be greater than 0" in zero.json()["message"]


def test_a_large_valid_body_is_decoded_by_a_worker(pooled: Service) -> None:
    # Above the size decoded on the event loop: the same answer, the same errors.
    atoms = [f"HasSize(Box{i}, D1)" for i in range(4000)]
    response = pooled.client.post(
        "/steps", json={"evidence": [*atoms, "HasSize(Box0, D9, D1)"], "evidence_name": "big.db"}
    )
    assert response.status_code == 400
    assert response.json()["line"] == 4001 and response.json()["file"] == "big.db"
    typo = pooled.client.post("/steps", json={"evidence": atoms, "evidense": 1})
    assert typo.status_code == 422
    assert "body.evidense: Extra inputs are not permitted" in typo.json()["message"]


def test_a_worker_killed_from_outside_is_a_json_500_and_is_replaced(
    kb_file: Path, zhu2014: Path
) -> None:
    with ServerThread(kb_file, options=ServiceOptions(workers=1)) as server:
        pool = server.app.state.pool
        (pid,) = pool.pids
        with httpx.Client(base_url=server.url, timeout=60) as client:
            answers: list[httpx.Response] = []
            asked = threading.Thread(
                target=lambda: answers.append(client.post("/query", json=HEAVY))
            )
            asked.start()
            time.sleep(0.5)
            os.kill(pid, signal.SIGKILL)  # as the kernel does when memory runs out
            asked.join(timeout=30)
            (answer,) = answers
            assert answer.status_code == 500
            body = answer.json()
            assert body["error"] == "WorkerCrashedError"
            assert body["message"] == (
                "the worker computing this request stopped (killed by signal 9: out of memory?)"
            )
            assert client.post("/query", json=_small(zhu2014, 1)).status_code == 200
            assert pool.pids != [pid]


def test_a_query_above_the_grounding_budget_is_refused(kb_file: Path) -> None:
    with serving(kb_file, ServiceOptions(workers=1, max_ground_literals=1000)) as service:
        started = time.perf_counter()
        response = service.client.post("/query", json=HEAVY)
        assert time.perf_counter() - started < 5
        assert response.status_code == 400
        body = response.json()
        assert body["error"] == "GroundingLimitError"
        assert "literals, above the limit of 1,000" in body["message"]


def test_a_query_above_the_atom_budget_is_refused(kb_file: Path) -> None:
    with serving(kb_file, ServiceOptions(workers=1, max_ground_atoms=1000)) as service:
        response = service.client.post("/query", json=HEAVY)
        assert response.status_code == 400
        body = response.json()
        assert body["error"] == "GroundingLimitError"
        assert "above the limit of 1,000" in body["message"]
        assert "--max-ground-atoms" in body["hint"] or "max_atoms" in body["hint"]
