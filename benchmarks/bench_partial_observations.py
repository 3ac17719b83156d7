"""Test objects without their HasWeight/HasSize atoms, under each world assumption.

    python benchmarks/bench_partial_observations.py   # writes results/partial_observations.json

A knowledge base learns the 40 training objects in one step (balanced strategy, each
category alone), with and without ``--functional auto`` (which finds HasWeight and
HasSize); the 22 test objects are queried with every property given, and without the
HasWeight/HasSize lines: open world (the model without '!'), functional blocks (with '!')
and closed world (``closed_world=["HasWeight", "HasSize"]``). ROC AUC and CLL over the
330 (object, affordance) pairs, the query's wall time, how many components were solved
exactly, and the warnings. Sampled components use seed 0.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from common import write_report

from mlncla.datasets import dataset_path
from mlncla.knowledge import CumulativeLearner, LearnerConfig
from mlncla.knowledge.functional import declare_functional
from mlncla.metrics import conditional_log_likelihood, roc_auc
from mlncla.model import Database
from mlncla.syntax import load_database, load_mln

HIDDEN = ("HasWeight", "HasSize")


def main() -> None:
    data = dataset_path("zhu2014")
    mln = load_mln(data / "affordance.mln")
    train = load_database(data / "train.db")
    test = load_database(data / "test.db")
    partial = Database(tuple(lit for lit in test.literals if lit.predicate not in HIDDEN))
    truth = {
        f"{lit.predicate}({','.join(lit.args)})"
        for lit in load_database(data / "test_truth.db").literals
    }
    config = LearnerConfig(strategy="balanced", query=("HasAffordance",))
    learners = {}
    for name, model in (
        ("plain", mln),
        ("functional", declare_functional(mln, "auto", [train])),
    ):
        learner = CumulativeLearner.from_mln(model, config)
        learner.learn(evidence=train)
        learners[name] = learner
    cases = [
        ("every property given", "plain", test, ()),
        ("open world", "plain", partial, ()),
        ("functional blocks", "functional", partial, ()),
        ("closed world", "plain", partial, HIDDEN),
    ]
    results = []
    for label, which, evidence, closed in cases:
        started = time.perf_counter()
        result = learners[which].query(evidence, closed_world=closed, seed=0)
        wall = time.perf_counter() - started
        labels = [n in truth for n in result.names()]
        d = result.diagnostics
        row = {
            "case": label,
            "roc_auc": roc_auc(labels, result.probabilities),
            "cll": conditional_log_likelihood(labels, result.probabilities),
            "query_s": wall,
            "exact_components": d.exact_components,
            "components": d.components,
            "warnings": list(d.warnings),
        }
        results.append(row)
        print(
            f"{label:<22} AUC {row['roc_auc']:.4f}  CLL {row['cll']:+.3f}  {wall:6.2f} s  "
            f"exact {d.exact_components}/{d.components}  {len(d.warnings)} warnings"
        )
    print(write_report("partial_observations", results))


if __name__ == "__main__":
    main()
