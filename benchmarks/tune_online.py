"""Choosing the ``online`` (and ``osl``) step size and passes on the training objects only.

    python benchmarks/tune_online.py            # writes benchmarks/results/online_settings.json
    python benchmarks/tune_online.py --quick    # 4 splits instead of 10

The test objects never take part: each split shuffles the 40 *training* objects (seed
[1000, split]), streams the first 30 to a cumulative learner in 6 steps of 5 objects and
scores it on the other 10 (ROC AUC of their affordances given their other atoms). Every
(rate, passes) pair of the grid sees the same splits; the pair with the highest mean AUC
is the default of ``LearnerConfig.online_rate`` / ``online_passes``.
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import write_report

from mlncla.datasets import load_zhu2014
from mlncla.experiments.common import score
from mlncla.knowledge import CumulativeLearner, LearnerConfig

RATES = (0.1, 0.25, 0.5, 1.0)
PASSES = (1, 3, 5, 10)


def split_auc(config: LearnerConfig, split: int) -> float:
    data = load_zhu2014()
    rng = np.random.default_rng([1000, split])
    order = [str(o) for o in rng.permutation(np.array(data.train_objects, dtype=object))]
    stream, held_out = order[:30], order[30:]
    learner = CumulativeLearner.from_mln(data.mln, config)
    for k in range(0, len(stream), 5):
        learner.learn(evidence=data.training(stream[k : k + 5]))
    others = [p.name for p in data.mln.signature.predicates if p.name != data.query]
    result = learner.query(data.training(held_out, predicates=others))
    truth = frozenset(
        f"{lit.predicate}({','.join(lit.args)})"
        for lit in data.training(held_out, predicates=[data.query]).literals
        if lit.truth == 1
    )
    return score(result, truth)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--strategy", default="online")
    args = parser.parse_args()
    splits = range(4 if args.quick else 10)
    results: list[dict[str, Any]] = []
    for rate, passes in itertools.product(RATES, PASSES):
        config = LearnerConfig(
            strategy=args.strategy,
            query=("HasAffordance",),
            training="online",
            online_rate=rate,
            online_passes=passes,
        )
        aucs = [split_auc(config, split) for split in splits]
        results.append(
            {
                "strategy": args.strategy,
                "rate": rate,
                "passes": passes,
                "held_out_auc": statistics.fmean(aucs),
                "per_split": aucs,
            }
        )
        print(f"rate {rate:<5} passes {passes:<3} held-out AUC {results[-1]['held_out_auc']:.4f}")
    best = max(results, key=lambda r: r["held_out_auc"])
    print(f"best: rate {best['rate']}, passes {best['passes']} ({best['held_out_auc']:.4f})")
    write_report(f"{args.strategy}_settings", results)


if __name__ == "__main__":
    main()
