"""The HTTP service under a robot-like load (issue: a knowledge base a robot can live with).

    python benchmarks/bench_service.py       # writes benchmarks/results/service.json

``mlncla serve`` runs in its own process on 127.0.0.1; 8 client threads (one httpx client
each) share one work list: 500 queries of the 22 test objects (``test.db``: 330
HasAffordance marginals each) and 40 learning steps of 5 new objects each (the training
objects, renamed so that every step brings new constants), interleaved (a step after
every ~12 queries). Bounded: at most 540 requests and ``TIME_LIMIT`` seconds.

Four runs: the default service, whose deterministic answers are cached per step (the
same question at the same step is computed once), and ``query_cache=0``, where every
query is computed; each *saturating* (every client sends its next request as soon as
the last is answered: 8 requests always in flight, so latencies include queueing) and
*paced* (every client sends one request every ``PACE`` seconds, as a robot's perception
loop does; latencies are then mostly service time). Reported per run: errors (non-2xx
answers and exceptions), lost steps (steps answered 201 but missing from the history, or
their objects missing from the knowledge), p50/p99 latencies seen by the clients, and
the server's own compute time per uncached query and per step (``wall_time`` in the
answers: no HTTP, no queueing), which depends less on how loaded the machine is. A
fifth run has one client sending the same work one request at a time (no cache): the
latency of a request that does not wait for others.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import httpx

sys.path.insert(0, str(Path(__file__).parent))
from common import write_report

from mlncla.datasets import dataset_path
from mlncla.knowledge import LearnerConfig
from mlncla.model import Database, GroundLiteral
from mlncla.store import KnowledgeBase
from mlncla.syntax import format_database, load_database, load_mln

CLIENTS = 8
QUERIES = 500
STEPS = 40
STEP_OBJECTS = 5
TIME_LIMIT = 300.0  # seconds for one run, all clients together
PACE = 0.25  # seconds between one client's requests in the paced runs (8 clients: 32/s)
TARGETS = {"query_p50_s": 0.010, "step_p50_s": 0.100, "errors": 0, "lost_steps": 0}


def _steps(data: Path) -> list[tuple[str, str]]:
    train = load_database(data / "train.db")
    objects = list(dict.fromkeys(lit.args[0] for lit in train.literals))
    steps = []
    for step in range(STEPS):
        chosen = {objects[(step * STEP_OBJECTS + k) % len(objects)] for k in range(STEP_OBJECTS)}
        literals = tuple(
            GroundLiteral(lit.predicate, (f"{lit.args[0]}_{step}", *lit.args[1:]), lit.truth)
            for lit in train.literals
            if lit.args[0] in chosen
        )
        steps.append((f"step{step:02d}.db", format_database(Database(literals))))
    return steps


def _work(steps: list[tuple[str, str]], test: str) -> list[tuple[str, dict[str, Any]]]:
    every = QUERIES // STEPS
    work: list[tuple[str, dict[str, Any]]] = []
    queries = 0
    for name, text in steps:
        work.append(("step", {"evidence": text, "evidence_name": name}))
        for _ in range(every):
            work.append(("query", {"evidence": test, "evidence_name": "test.db"}))
            queries += 1
    work += [("query", {"evidence": test, "evidence_name": "test.db"})] * (QUERIES - queries)
    return work


def _start(kb: Path, cache: int) -> tuple[subprocess.Popen[str], str]:
    command = [sys.executable, "-m", "mlncla", "serve", str(kb), "--port", "0"]
    command += ["--log-level", "warning", "--query-cache", str(cache)]
    server = subprocess.Popen(command, stderr=subprocess.PIPE, text=True)
    assert server.stderr is not None
    line = server.stderr.readline()
    url = line.split(" on ", 1)[1].split()[0]
    return server, url


def _percentiles(times: list[float]) -> dict[str, float | int]:
    if not times:
        return {"count": 0}
    ordered = sorted(times)
    return {
        "count": len(ordered),
        "p50_s": statistics.median(ordered),
        "p99_s": ordered[min(len(ordered) - 1, round(0.99 * (len(ordered) - 1)))],
        "max_s": ordered[-1],
    }


def run(cache: int, pace: float | None, clients: int = CLIENTS) -> dict[str, Any]:
    data = dataset_path("zhu2014")
    config = LearnerConfig(strategy="balanced", query=("HasAffordance",))
    steps = _steps(data)
    work = _work(steps, (data / "test.db").read_text())
    with tempfile.TemporaryDirectory() as folder:
        kb = Path(folder) / "robot.kb"
        KnowledgeBase.create(kb, load_mln(data / "affordance.mln"), config).close()
        server, url = _start(kb, cache)
        try:
            with httpx.Client(base_url=url, timeout=60) as warm:  # numba, imports, caches
                warm.post("/query", json=work[1][1]).raise_for_status()
            lock = threading.Lock()
            latencies: dict[str, list[float]] = {"query": [], "step": []}
            computed: dict[str, list[float]] = {"query": [], "step": []}  # server-side
            errors: list[str] = []
            accepted: list[str] = []
            cached = 0
            position = 0
            started = time.perf_counter()

            def client(number: int) -> None:
                nonlocal position, cached
                slot = started + number * (pace or 0) / clients
                with httpx.Client(base_url=url, timeout=60) as http:
                    while time.perf_counter() - started < TIME_LIMIT:
                        if pace is not None:
                            time.sleep(max(0.0, slot - time.perf_counter()))
                            slot += pace
                        with lock:
                            if position == len(work):
                                return
                            kind, body = work[position]
                            position += 1
                        begin = time.perf_counter()
                        try:
                            response = http.post(
                                "/steps" if kind == "step" else "/query", json=body
                            )
                        except httpx.HTTPError as error:
                            with lock:
                                errors.append(f"{kind}: {error!r}")
                            continue
                        elapsed = time.perf_counter() - begin
                        with lock:
                            if response.is_success:
                                latencies[kind].append(elapsed)
                                answer = response.json()
                                if kind == "step":
                                    accepted.append(body["evidence_name"])
                                    computed[kind].append(answer["wall_time"])
                                elif answer["cached"]:
                                    cached += 1
                                else:
                                    computed[kind].append(answer["wall_time"])
                            else:
                                errors.append(f"{kind}: {response.status_code} {response.text}")

            threads = [threading.Thread(target=client, args=(n,)) for n in range(clients)]
            for thread in threads:
                thread.start()
            for thread in threads:
                thread.join()
            wall = time.perf_counter() - started
            with httpx.Client(base_url=url, timeout=60) as http:
                history = http.get("/history", params={"limit": 10_000}).json()["steps"]
                known = set(http.get("/knowledge").json()["domains"]["object"])
        finally:
            server.terminate()
            server.wait(timeout=30)
            if server.stderr is not None:
                server.stderr.close()
    stored = [n for s in history if s["kind"] == "learn" for n in s["inputs"]]
    texts = dict(steps)
    lost = [
        name
        for name in accepted
        if name not in stored
        or not {lit.split("(")[1].split(",")[0] for lit in texts[name].splitlines()} <= known
    ]
    return {
        "load": "saturating" if pace is None else f"paced, one request per {pace:g} s per client",
        "query_cache": cache,
        "clients": clients,
        "requests": len(work),
        "completed": sum(len(v) for v in latencies.values()),
        "wall_s": wall,
        "errors": len(errors),
        "error_samples": errors[:5],
        "lost_steps": len(lost) + (STEPS - len(accepted)),
        "steps_in_history": len(stored),
        "queries_answered_from_cache": cached,
        "query_22_test_objects": _percentiles(latencies["query"]),
        "step_5_objects": _percentiles(latencies["step"]),
        # the server's own compute time (no HTTP, no queueing; uncached queries only)
        "server_compute_query": _percentiles(computed["query"]),
        "server_compute_step": _percentiles(computed["step"]),
    }


def main() -> None:
    results = [run(cache, pace) for pace in (None, PACE) for cache in (256, 0)]
    results.append(run(0, None, clients=1))  # one client, one request at a time: no queueing
    load = os.getloadavg()
    for result in results:
        result["targets"] = TARGETS
        result["meets_targets"] = (
            result["errors"] == 0
            and result["lost_steps"] == 0
            and result["query_22_test_objects"]["p50_s"] <= TARGETS["query_p50_s"]
            and result["step_5_objects"]["p50_s"] <= TARGETS["step_p50_s"]
        )
        result["load_average_1_5_15"] = load
        print(
            f"{result['load'].split(',')[0]:<10} {result['clients']} clients, "
            f"cache {result['query_cache']:>3}: "
            f"{result['completed']}/{result['requests']} "
            f"requests in {result['wall_s']:.1f} s, {result['errors']} errors, "
            f"{result['lost_steps']} lost steps, {result['queries_answered_from_cache']} cached; "
            f"query p50 {result['query_22_test_objects']['p50_s'] * 1000:.1f} ms "
            f"p99 {result['query_22_test_objects']['p99_s'] * 1000:.1f} ms; "
            f"step p50 {result['step_5_objects']['p50_s'] * 1000:.1f} ms "
            f"p99 {result['step_5_objects']['p99_s'] * 1000:.1f} ms; server compute p50: "
            f"query {result['server_compute_query'].get('p50_s', 0) * 1000:.1f} ms, "
            f"step {result['server_compute_step']['p50_s'] * 1000:.1f} ms"
        )
    path = write_report("service", results)
    print(f"wrote {path} (cpus: {os.cpu_count()})")


if __name__ == "__main__":
    main()
