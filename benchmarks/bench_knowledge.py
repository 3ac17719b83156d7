"""One MLN-CLA learning step on the affordance knowledge base (issue: cumulative learner).

    python benchmarks/bench_knowledge.py        # writes benchmarks/results/knowledge.json

After warm-up: a step that adds 5 new training objects (all 4 categories touched), in
memory (``CumulativeLearner.learn``) and stored (``KnowledgeBase.learn``: one SQLite
transaction with the full snapshot), per strategy and training mode (each strategy's own,
and the paper's strategies trained jointly). Also the test AUC after all 8 steps.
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
from mlncla.experiments import roc_auc
from mlncla.knowledge import CumulativeLearner, LearnerConfig
from mlncla.model import Database
from mlncla.store import KnowledgeBase
from mlncla.syntax import load_database, load_mln


def main() -> None:
    data = dataset_path("zhu2014")
    mln = load_mln(data / "affordance.mln")
    train = load_database(data / "train.db")
    test = load_database(data / "test.db")
    truth = {
        f"{lit.predicate}({','.join(lit.args)})"
        for lit in load_database(data / "test_truth.db").literals
    }
    objects = list(dict.fromkeys(lit.args[0] for lit in train.literals))
    batches = [
        Database(tuple(lit for lit in train.literals if lit.args[0] in set(objects[i : i + 5])))
        for i in range(0, 40, 5)
    ]
    results = []
    learners = [(s, None) for s in ("naive", "conservative", "balanced", "bayes")]
    learners += [(s, "joint") for s in ("naive", "conservative", "balanced", "bayes")]
    learners += [("laplace", None), ("laplace-full", None), ("online", None)]
    for strategy, training in learners:
        config = LearnerConfig(strategy=strategy, query=("HasAffordance",), training=training)
        learner = CumulativeLearner.from_mln(mln, config)
        memory = []
        for batch in batches:
            start = time.perf_counter()
            report = learner.learn(evidence=batch)
            memory.append(time.perf_counter() - start)
            assert report.categories_touched == (1, 2, 3, 4)
        result = learner.query(test)
        auc = roc_auc([n in truth for n in result.names()], result.probabilities)
        stored = []
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "kb.sqlite"
            with KnowledgeBase.create(path, mln, config) as kb:
                for batch in batches:
                    start = time.perf_counter()
                    kb.learn(evidence=[batch])
                    stored.append(time.perf_counter() - start)
            # the write-ahead log is folded into the file when the last connection closes
            kb_bytes = path.stat().st_size
        row = {
            "strategy": strategy,
            "training": config.training_mode,
            "step_in_memory": {"median_s": statistics.median(memory[1:]), "max_s": max(memory[1:])},
            "step_stored": {"median_s": statistics.median(stored[1:]), "max_s": max(stored[1:])},
            "target_s": 0.1,
            "test_auc_after_8_steps": auc,
            "kb_bytes_after_8_steps": kb_bytes,
            "kb_bytes_target": 2_000_000,
        }
        results.append(row)
        print(
            f"{strategy:<13} {config.training_mode:<9} "
            f"step {row['step_in_memory']['median_s'] * 1000:6.1f} ms in memory, "
            f"{row['step_stored']['median_s'] * 1000:6.1f} ms stored; "
            f"test AUC after 8 steps {auc:.4f}; KB {kb_bytes / 1e6:.2f} MB"
        )
    print(f"wrote {write_report('knowledge', results)}")


if __name__ == "__main__":
    main()
