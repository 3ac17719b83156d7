"""The knowledge-base API on the affordance KB: a zero-shot query through ``kb.query``
(the step's learner and its query MLN kept between queries) against building a learner
per query (``CumulativeLearner(kb.knowledge(), kb.config).query``, what a script had to
write before ``kb.query``), and the size of a step report's repr.

    python benchmarks/bench_kb_api.py        # writes benchmarks/results/kb_api.json
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from common import write_report

from mlncla.datasets import dataset_path
from mlncla.knowledge import CumulativeLearner, LearnerConfig
from mlncla.model import Database
from mlncla.store import KnowledgeBase
from mlncla.syntax import load_database, load_mln

REPEATS = 10


def _median_ms(run: object) -> float:
    times = []
    for _ in range(REPEATS):
        started = time.perf_counter()
        run()  # type: ignore[operator]
        times.append(time.perf_counter() - started)
    return statistics.median(times) * 1000


def main() -> None:
    data = dataset_path("zhu2014")
    train = load_database(data / "train.db")
    objects = list(dict.fromkeys(lit.args[0] for lit in train.literals))[:5]
    step = [lit for lit in train.literals if lit.args[0] in objects]
    scene = ["IsA(Jug, Container)"]
    config = LearnerConfig(query=("HasAffordance",))
    with tempfile.TemporaryDirectory() as folder:
        kb = KnowledgeBase.create(
            Path(folder) / "zhu.kb", load_mln(data / "affordance.mln"), config
        )
        report = kb.learn(evidence=Database(tuple(step)))
        kb.query(scene)  # warm-up (numba, caches)
        kept = _median_ms(lambda: kb.query(scene))
        rebuilt = _median_ms(lambda: CumulativeLearner(kb.knowledge(), kb.config).query(scene))
        kb.close()
    results = [
        {
            "case": "zero-shot query of one object (IsA only), affordance KB after one step",
            "kb_query_ms": round(kept, 2),
            "learner_per_query_ms": round(rebuilt, 2),
            "repeats": REPEATS,
        },
        {
            "case": "repr of a 5-object step report",
            "formulas": len(report.formulas),
            "repr_characters": len(repr(report)),
            "json_characters": len(str(report.to_json())),
        },
    ]
    for row in results:
        print(row)
    print(write_report("kb_api", results))


if __name__ == "__main__":
    main()
