"""How long the dashboard's pages take, on knowledge bases of 8 and 40 steps.

    python benchmarks/bench_dashboard.py      # writes benchmarks/results/dashboard.json

Each knowledge base holds the affordance model and steps of 5 training objects each
(renamed per step, so that every step brings new constants). It is served with one worker
(``ServerThread``), and every page is fetched over HTTP: once cold (the worker has read
nothing of that step yet) and ``REPEAT`` times more (median). The trajectory page plots
two formulas over every step; the query page answers the zero-shot query of one object.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx

sys.path.insert(0, str(Path(__file__).parent))
from common import write_report

from mlncla.datasets import dataset_path
from mlncla.knowledge import LearnerConfig
from mlncla.model import Database
from mlncla.model.evidence import GroundLiteral
from mlncla.service import ServerThread, ServiceOptions
from mlncla.store import KnowledgeBase
from mlncla.syntax import load_database, load_mln

STEPS = (8, 40)
REPEAT = 5
FORMULAS = [
    "HasWeight(o, W1) => HasAffordance(o, Grasp)",
    "HasSize(o, D1) => HasAffordance(o, Grasp)",
]
EVIDENCE = "IsA(Cup, Container)\nHasSize(Cup, D1)\nHasWeight(Cup, W1)"


def _knowledge_base(path: Path, steps: int) -> None:
    data = dataset_path("zhu2014")
    train = load_database(data / "train.db")
    objects = list(dict.fromkeys(lit.args[0] for lit in train.literals))
    config = LearnerConfig(strategy="balanced", query=("HasAffordance",))
    with KnowledgeBase.create(path, load_mln(data / "affordance.mln"), config) as kb:
        for step in range(steps):
            chosen = {objects[(step * 5 + k) % len(objects)] for k in range(5)}
            literals = tuple(
                GroundLiteral(lit.predicate, (f"{lit.args[0]}_s{step}", *lit.args[1:]), lit.truth)
                for lit in train.literals
                if lit.args[0] in chosen
            )
            kb.learn(evidence=[Database(literals)])


def _page(client: httpx.Client, method: str, path: str, **kwargs: Any) -> float:
    started = time.perf_counter()
    response = client.request(method, path, **kwargs)
    elapsed = time.perf_counter() - started
    response.raise_for_status()
    return elapsed


def main() -> None:
    pages: list[tuple[str, str, str, dict[str, Any]]] = [
        ("summary", "GET", "/", {}),
        ("timeline", "GET", "/dashboard/timeline", {}),
        ("formulas", "GET", "/dashboard/formulas", {"params": {"sort": "weight"}}),
        ("trajectory", "GET", "/dashboard/trajectory", {"params": {"formula": FORMULAS}}),
        ("query", "POST", "/dashboard/query", {"data": {"evidence": EVIDENCE}}),
    ]
    results = []
    with tempfile.TemporaryDirectory() as folder:
        for steps in STEPS:
            path = Path(folder) / f"robot{steps}.kb"
            started = time.perf_counter()
            _knowledge_base(path, steps)
            built = time.perf_counter() - started
            with (
                ServerThread(path, options=ServiceOptions(workers=1)) as server,
                httpx.Client(base_url=server.url, timeout=120) as client,
            ):
                for name, method, page, kwargs in pages:
                    cold = _page(client, method, page, **kwargs)
                    warm = [_page(client, method, page, **kwargs) for _ in range(REPEAT)]
                    row = {
                        "steps": steps,
                        "page": name,
                        "cold_s": cold,
                        "median_s": statistics.median(warm),
                        "repeat": REPEAT,
                        "build_s": built,
                    }
                    results.append(row)
                    print(
                        f"{steps:3d} steps  {name:10s}  cold {cold * 1000:7.1f} ms  "
                        f"median {row['median_s'] * 1000:7.1f} ms",
                        flush=True,
                    )
    print(f"wrote {write_report('dashboard', results)}")


if __name__ == "__main__":
    main()
