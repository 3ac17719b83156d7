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

Then, written to ``benchmarks/results/service_workers.json`` (``--part workers`` runs
only these): the throughput of computed queries (every query about new objects, so none
is answered from the cache) with 1 and with 8 clients that never pause (alternated over
``ROUNDS`` rounds; the median ratio), served by the
default worker pool (one process per core; target: 8 clients get >= 1.6x one client's
throughput on 2 cores), and the latency of a 4 MiB body of the wrong type
(``{"evidence": [1, 1, ...]}``; target <= 1 s), with ``/health``'s latency measured
meanwhile, on an idle server and while a query past its time limit runs.
"""

from __future__ import annotations

import argparse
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
from mlncla.syntax import format_database, load_database, load_mln, parse_database

CLIENTS = 8
QUERIES = 500
STEPS = 40
STEP_OBJECTS = 5
TIME_LIMIT = 300.0  # seconds for one run, all clients together
PACE = 0.25  # seconds between one client's requests in the paced runs (8 clients: 32/s)
TARGETS = {"query_p50_s": 0.010, "step_p50_s": 0.100, "errors": 0, "lost_steps": 0}
THROUGHPUT_QUERIES = {1: 40, 8: 120}  # computed queries per run, by clients
THROUGHPUT_TARGET = 1.6  # 8 clients / 1 client, on 2 cores
ROUNDS = 3  # of 1 client then 8; the median ratio is reported
WRONG_TYPED = b'{"evidence": [' + b",".join([b"1"] * (2 * 2**20 - 10)) + b"]}"  # 4 MiB
WRONG_TYPED_TARGET_S = 1.0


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


def _start(kb: Path, cache: int, *extra: str) -> tuple[subprocess.Popen[str], str]:
    command = [sys.executable, "-m", "mlncla", "serve", str(kb), "--port", "0"]
    command += ["--log-level", "warning", "--query-cache", str(cache), *extra]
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


def _renamed(test: str, number: int) -> str:
    """test.db with every object renamed (``Bowl`` -> ``Bowl_q7``): a new question."""
    database = parse_database(test)
    literals = tuple(
        GroundLiteral(lit.predicate, (f"{lit.args[0]}_q{number}", *lit.args[1:]), lit.truth)
        for lit in database.literals
    )
    return format_database(Database(literals))


def throughput(url: str, test: str, clients: int, first: int) -> dict[str, Any]:
    """``clients`` threads that never pause share THROUGHPUT_QUERIES[clients] queries."""
    count = THROUGHPUT_QUERIES[clients]
    bodies = [{"evidence": _renamed(test, first + n)} for n in range(count)]
    lock = threading.Lock()
    latencies: list[float] = []
    computed: list[float] = []
    errors: list[str] = []
    position = 0

    def client() -> None:
        nonlocal position
        with httpx.Client(base_url=url, timeout=120) as http:
            while True:
                with lock:
                    if position == count:
                        return
                    body = bodies[position]
                    position += 1
                begin = time.perf_counter()
                response = http.post("/query", json=body)
                elapsed = time.perf_counter() - begin
                with lock:
                    if response.is_success and not response.json()["cached"]:
                        latencies.append(elapsed)
                        computed.append(response.json()["wall_time"])
                    else:
                        errors.append(f"{response.status_code} {response.text[:200]}")

    started = time.perf_counter()
    threads = [threading.Thread(target=client) for _ in range(clients)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    wall = time.perf_counter() - started
    return {
        "clients": clients,
        "queries": count,
        "errors": len(errors),
        "error_samples": errors[:3],
        "wall_s": wall,
        "queries_per_s": len(latencies) / wall,
        "latency": _percentiles(latencies),
        "server_compute": _percentiles(computed),
    }


def _burn(count: int) -> float:
    started = time.perf_counter()
    total = 0
    for number in range(count):
        total += number * number
    return time.perf_counter() - started


def machine_parallelism(workers: int = 2, count: int = 3_000_000) -> float:
    """How much faster ``workers`` processes do ``workers`` equal pieces of pure CPU work
    than one process (2.0 on an idle 2-core machine; less when others use the cores):
    the ceiling of any speed-up from the worker pool at the time of the run."""
    import multiprocessing

    alone = _burn(count)
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        pool.map(_burn, [1000] * workers)  # started
        started = time.perf_counter()
        pool.map(_burn, [count] * workers)
        together = time.perf_counter() - started
    return workers * alone / together


def _health_while(url: str, action: Any) -> tuple[Any, dict[str, float | int]]:
    """``action()``'s result, and /health's latencies (every 20 ms) while it runs."""
    done = threading.Event()
    seen: list[float] = []

    def probe() -> None:
        with httpx.Client(base_url=url, timeout=30) as http:
            while not done.is_set():
                begin = time.perf_counter()
                http.get("/health").raise_for_status()
                seen.append(time.perf_counter() - begin)
                time.sleep(0.02)

    thread = threading.Thread(target=probe)
    thread.start()
    try:
        result = action()
    finally:
        done.set()
        thread.join()
    return result, _percentiles(seen)


def wrong_typed_bodies(url: str, heavy: bool) -> dict[str, Any]:
    """Five 4 MiB bodies of the wrong type, one after another (``heavy``: while a query
    past its 5 s time limit runs)."""
    heavy_thread = None
    if heavy:
        body = {"evidence": [f"HasSize(Crate{i}, D2)" for i in range(60)], "timeout": 5}
        heavy_thread = threading.Thread(
            target=lambda: httpx.post(url + "/query", json=body, timeout=60)
        )
        heavy_thread.start()
        time.sleep(0.5)

    def send() -> list[tuple[int, float]]:
        answers = []
        with httpx.Client(base_url=url, timeout=60) as http:
            for _ in range(5):
                begin = time.perf_counter()
                response = http.post(
                    "/query", content=WRONG_TYPED, headers={"content-type": "application/json"}
                )
                answers.append((response.status_code, time.perf_counter() - begin))
        return answers

    answers, health = _health_while(url, send)
    if heavy_thread is not None:
        heavy_thread.join()
    latencies = [elapsed for _, elapsed in answers]
    return {
        "while": "a query past its time limit runs" if heavy else "idle",
        "body_bytes": len(WRONG_TYPED),
        "statuses": sorted({status for status, _ in answers}),
        "latency": _percentiles(latencies),
        "target_s": WRONG_TYPED_TARGET_S,
        "meets_target": max(latencies) <= WRONG_TYPED_TARGET_S,
        "health_meanwhile": health,
    }


def workers_part() -> list[dict[str, Any]]:
    data = dataset_path("zhu2014")
    config = LearnerConfig(strategy="balanced", query=("HasAffordance",))
    test = (data / "test.db").read_text()
    with tempfile.TemporaryDirectory() as folder:
        kb = Path(folder) / "robot.kb"
        KnowledgeBase.create(kb, load_mln(data / "affordance.mln"), config).close()
        server, url = _start(kb, 256)
        try:
            with httpx.Client(base_url=url, timeout=60) as warm:  # each worker, once
                for n in range(8):
                    warm.post("/query", json={"evidence": _renamed(test, 10_000 + n)})
            parallel_before = machine_parallelism()
            # Alternated, so that a change in the machine's load affects both alike.
            rounds = []
            for number in range(ROUNDS):
                one = throughput(url, test, 1, 2000 * number)
                eight = throughput(url, test, 8, 2000 * number + 1000)
                rounds.append((one, eight, eight["queries_per_s"] / one["queries_per_s"]))
            parallel_after = machine_parallelism()
            one, eight, ratio = sorted(rounds, key=lambda r: r[2])[len(rounds) // 2]  # median
            bodies = [wrong_typed_bodies(url, heavy) for heavy in (False, True)]
        finally:
            server.terminate()
            server.wait(timeout=30)
            if server.stderr is not None:
                server.stderr.close()
    print(
        f"computed queries (median of {ROUNDS} rounds: "
        f"{', '.join(f'{r[2]:.2f}x' for r in rounds)}): 1 client {one['queries_per_s']:.1f}/s, "
        f"8 clients {eight['queries_per_s']:.1f}/s: {ratio:.2f}x (target >= {THROUGHPUT_TARGET}x), "
        f"errors {one['errors'] + eight['errors']}; the machine's own speed-up of 2 "
        f"processes over 1 meanwhile: {parallel_before:.2f}x before, {parallel_after:.2f}x after"
    )
    for result in bodies:
        print(
            f"4 MiB wrong-typed body ({result['while']}): statuses {result['statuses']}, "
            f"p50 {result['latency']['p50_s'] * 1000:.0f} ms, max "
            f"{result['latency']['max_s'] * 1000:.0f} ms; /health meanwhile p99 "
            f"{result['health_meanwhile']['p99_s'] * 1000:.1f} ms "
            f"({result['health_meanwhile']['count']} probes)"
        )
    load = os.getloadavg()
    return [
        {
            "measure": "computed query throughput, clients that never pause",
            "workers": os.cpu_count(),
            "one_client": one,
            "eight_clients": eight,
            "ratio": ratio,
            "ratios_of_rounds": [r[2] for r in rounds],
            "target_ratio": THROUGHPUT_TARGET,
            "meets_target": ratio >= THROUGHPUT_TARGET,
            # pure CPU work in 2 processes vs 1 just before and after: the ceiling
            "machine_parallel_speedup_before_after": [parallel_before, parallel_after],
            "load_average_1_5_15": load,
        },
        *({"measure": "4 MiB wrong-typed body", **b, "load_average_1_5_15": load} for b in bodies),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--part", choices=("all", "robot", "workers"), default="all")
    part = parser.parse_args().part
    if part in ("all", "workers"):
        path = write_report("service_workers", workers_part())
        print(f"wrote {path} (cpus: {os.cpu_count()})")
    if part in ("all", "robot"):
        robot()


def robot() -> None:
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
