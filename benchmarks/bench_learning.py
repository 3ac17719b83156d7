"""Weight learning time on the bundled affordance data (issue: weight learning).

    python benchmarks/bench_learning.py         # writes benchmarks/results/learning.json

Discriminative (CLL of HasAffordance, exact, PSCG) and generative (weighted PLL, L-BFGS)
learning of the 1,414 formula weights on all 40 training objects and on the first 5, with
the test-set ROC AUC of each learned model (330 pairs). Times are medians after warm-up.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from common import timed, write_report

from mlncla.datasets import dataset_path
from mlncla.experiments import roc_auc
from mlncla.inference import infer
from mlncla.learning import learn_weights
from mlncla.model import Database
from mlncla.syntax import load_database, load_evidence, load_mln

TARGETS = {("discriminative", 40): 0.3, ("discriminative", 5): 0.05, ("generative", 40): 0.1}
ALCHEMY = {("discriminative", 40): 8.7, ("discriminative", 5): 8.7, ("generative", 40): 0.84}


def first_objects(database: Database, count: int) -> Database:
    objects: list[str] = []
    for literal in database.literals:
        if literal.args[0] not in objects:
            objects.append(literal.args[0])
    keep = set(objects[:count])
    return Database(tuple(lit for lit in database.literals if lit.args[0] in keep))


def main() -> None:
    data = dataset_path("zhu2014")
    mln = load_mln(data / "affordance.mln")
    train = load_database(data / "train.db")
    evidence = load_evidence(mln, [data / "test.db"], query=["HasAffordance"])
    truth = {
        f"{lit.predicate}({','.join(lit.args)})"
        for lit in load_database(data / "test_truth.db").literals
    }
    results = []
    for method in ("discriminative", "generative"):
        for count in (40, 5):
            database = train if count == 40 else first_objects(train, count)
            query = ["HasAffordance"] if method == "discriminative" else []

            def run(database: Database = database, method: str = method, query: list[str] = query):  # type: ignore[no-untyped-def]
                return learn_weights(mln, [database], method=method, query=query)

            timing = timed(run, repeat=7, warmup=2)
            learned = run()
            result = infer(learned.mln, evidence, query=["HasAffordance"])
            names = result.names()
            auc = roc_auc([n in truth for n in names], result.probabilities)
            results.append(
                {
                    "method": method,
                    "optimizer": learned.optimizer,
                    "objects": count,
                    "weights": len(learned.mln),
                    "iterations": learned.iterations,
                    "converged": learned.converged,
                    "time": timing,
                    "target_s": TARGETS.get((method, count)),
                    "alchemy_s": ALCHEMY.get((method, count)),
                    "test_auc": auc,
                }
            )
            print(
                f"{method:<15} {count:>2} objects  {timing['median_s'] * 1000:7.1f} ms  "
                f"{learned.iterations:4d} iterations  test AUC {auc:.4f}"
            )
    print(f"wrote {write_report('learning', results)}")


if __name__ == "__main__":
    main()
