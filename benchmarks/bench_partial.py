"""Partial observations on the bundled affordance data (issue: partial observations).

    python benchmarks/bench_partial.py        # writes benchmarks/results/partial.json

Weights learned discriminatively on ``train.db`` (as ``mlncla learn affordance.mln -t
train.db -q HasAffordance``), then HasAffordance inferred for the 22 test objects of
``test.db`` with every ``HasWeight`` and ``HasSize`` line removed: the robot has not lifted
or measured them. Scored against ``test_truth.db`` (ROC AUC and CLL over the 330
object-affordance pairs); the query timed in process, warm (median of 20 calls), evidence
loaded once. Variants:

* ``functional``: ``HasWeight(object, weight!)``, ``HasSize(object, size!)`` declared
  exactly-one; each object's component (15 affordances, a 4-valued weight, a 3-valued
  size) is solved exactly by variable elimination (target: exact_components = 22, AUC >=
  0.975, <= 30 ms);
* ``functional-sampled``: the same model with elimination off (``exact_max_table=0``):
  what ``auto`` did before (Gibbs/MC-SAT on 22-atom components);
* ``open``: the declarations without ``!`` (each weight and size atom independent, open
  world), now also exact by elimination; ``open-sampled`` as it was;
* ``observed``: the original ``test.db``, every property given (the reference score).
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).parent))
from common import write_report

from mlncla.datasets import dataset_path
from mlncla.inference import infer
from mlncla.learning import learn_weights
from mlncla.metrics import conditional_log_likelihood, roc_auc
from mlncla.model.mln import MLN
from mlncla.syntax import load_database, load_evidence, load_mln

QUERY = ["HasAffordance"]
FUNCTIONAL = {
    "HasWeight(object, weight)": "HasWeight(object, weight!)",
    "HasSize(object, size)": "HasSize(object, size!)",
}


def _model(folder: Path, functional: bool) -> MLN:
    text = (dataset_path("zhu2014") / "affordance.mln").read_text()
    if functional:
        for plain, block in FUNCTIONAL.items():
            assert plain in text, plain
            text = text.replace(plain, block)
    path = folder / ("functional.mln" if functional else "open.mln")
    path.write_text(text)
    return load_mln(path)


def _unobserved_test(folder: Path) -> Path:
    lines = (dataset_path("zhu2014") / "test.db").read_text().splitlines()
    kept = [line for line in lines if not line.startswith(("HasWeight", "HasSize"))]
    path = folder / "test_unobserved.db"
    path.write_text("\n".join(kept) + "\n")
    return path


def _truth() -> frozenset[str]:
    database = load_database(dataset_path("zhu2014") / "test_truth.db")
    return frozenset(
        f"{lit.predicate}({','.join(lit.args)})"
        for lit in database.literals
        if lit.predicate == "HasAffordance" and lit.truth == 1
    )


def _case(name: str, mln: MLN, test_db: Path, **options: Any) -> dict[str, Any]:
    evidence = load_evidence(mln, [test_db], query=QUERY)

    def query() -> Any:
        return infer(mln, evidence, query=QUERY, seed=1, **options)

    result = query()
    truth = _truth()
    names = result.names()
    labels = [name in truth for name in names]
    wall, cpu = [], []
    for _ in range(20):
        started, started_cpu = time.perf_counter(), time.process_time()
        query()
        wall.append(time.perf_counter() - started)
        cpu.append(time.process_time() - started_cpu)
    d = result.diagnostics
    marginals = result.marginals()
    return {
        "case": name,
        "options": options,
        "query_atoms": len(names),
        "components": d.components,
        "largest_component": d.largest_component,
        "exact_components": d.exact_components,
        "enumerated_components": d.enumerated_components,
        "eliminated_components": d.eliminated_components,
        "sampled_components": d.sampled_components,
        "samplers": d.samplers,
        "largest_table": d.largest_table,
        "treewidth": d.treewidth,
        "solvers": list(d.solvers),
        "roc_auc": roc_auc(labels, result.probabilities),
        "cll": conditional_log_likelihood(labels, result.probabilities),
        "coffee_cup_pour_from": marginals.get("HasAffordance(Coffee_cup,PourFrom)"),
        "query_wall_s": {"median": statistics.median(wall), "min": min(wall)},
        "query_cpu_s": {"median": statistics.median(cpu), "min": min(cpu)},
        "warnings": len(d.warnings),
    }


def main() -> None:
    data = dataset_path("zhu2014")
    train = [load_database(data / "train.db")]
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        unobserved = _unobserved_test(folder)
        for functional in (True, False):
            started = time.perf_counter()
            learned = learn_weights(_model(folder, functional), train, query=QUERY).mln
            learn_s = time.perf_counter() - started
            kind = "functional" if functional else "open"
            for name, options in (
                (kind, {}),
                (f"{kind}-sampled", {"exact_max_table": 0}),
            ):
                row = _case(name, learned, unobserved, **options)
                row["learn_s"] = learn_s
                results.append(row)
            if functional:
                results.append(_case("observed", learned, data / "test.db"))
    path = write_report("partial", results)
    for r in results:
        print(
            f"{r['case']:<20} exact {r['exact_components']:>2}/{r['components']}  "
            f"AUC {r['roc_auc']:.4f}  CLL {r['cll']:+.4f}  "
            f"query {r['query_wall_s']['median'] * 1000:7.1f} ms wall, "
            f"{r['query_cpu_s']['median'] * 1000:7.1f} ms CPU"
        )
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
