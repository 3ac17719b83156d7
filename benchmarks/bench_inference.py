"""Grounding throughput and inference time (issue: grounding and inference engine).

    python benchmarks/bench_inference.py        # writes benchmarks/results/inference.json

* friends & smokers with 50, 200 and 1000 people (about 5 friends each, half the people's
  smoking known): ground clauses considered per second, and inference time (auto: exact
  where components are small, MC-SAT with 1000 samples elsewhere);
* the 22 test objects of the bundled affordance data with fixed (seeded) weights: 330
  query atoms, all solved exactly.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import timed, write_report

from mlncla.datasets import dataset_path
from mlncla.grounding import ground
from mlncla.inference import infer
from mlncla.model import Evidence
from mlncla.syntax import load_evidence, load_mln, parse_database, parse_mln

SMOKERS = """Smokes(person)
Cancer(person)
Friends(person, person)
1.5 Smokes(x) => Cancer(x)
1.1 Friends(x, y) => (Smokes(x) <=> Smokes(y))
"""


def smokers_evidence(people: int, seed: int = 0) -> str:
    rng = np.random.default_rng(seed)
    lines = []
    for p in range(people):
        for q in rng.choice(people, size=5, replace=False):
            if q != p:
                lines.append(f"Friends(P{p}, P{q})")
        if rng.random() < 0.5:
            lines.append(f"{'' if rng.random() < 0.3 else '!'}Smokes(P{p})")
    return "\n".join(lines) + "\n"


def bench_smokers(people: int) -> dict[str, object]:
    mln = parse_mln(SMOKERS)
    evidence = Evidence.from_databases(
        mln.signature, [parse_database(smokers_evidence(people))], query=["Smokes", "Cancer"]
    )
    network = ground(mln, evidence)
    considered = people * 1 + people * people * 2  # bindings x CNF clauses per formula
    grounding = timed(lambda: ground(mln, evidence), repeat=5)
    inference = timed(lambda: infer(mln, evidence, query=["Smokes", "Cancer"], seed=1), repeat=3)
    result = infer(mln, evidence, query=["Smokes", "Cancer"], seed=1)
    d = result.diagnostics
    return {
        "case": f"friends-smokers-{people}",
        "people": people,
        "ground_clauses_considered": considered,
        "ground_clauses_kept": network.clause_count,
        "grounding": grounding,
        "ground_clauses_per_s": considered / grounding["median_s"],
        "inference": inference,
        "query_atoms": len(result.atoms),
        "components": d.components,
        "largest_component": d.largest_component,
        "exact_components": d.exact_components,
        "sampled_components": d.sampled_components,
        "samples": 1000,
    }


def bench_affordance() -> dict[str, object]:
    data = dataset_path("zhu2014")
    mln = load_mln(data / "affordance.mln")
    mln = mln.with_weights(np.random.default_rng(0).normal(0, 1, len(mln)))
    evidence = load_evidence(mln, [data / "test.db"], query=["HasAffordance"])
    result = infer(mln, evidence, query=["HasAffordance"])
    assert result.exact.all()
    timing = timed(lambda: infer(mln, evidence, query=["HasAffordance"]), repeat=30, warmup=3)
    return {
        "case": "affordance-test-22-objects",
        "query_atoms": len(result.atoms),
        "formulas": len(mln),
        "factors": result.diagnostics.factors,
        "all_exact": bool(result.exact.all()),
        "inference": timing,
        "target_s": 0.020,
    }


def main() -> None:
    results = [bench_affordance()]
    for people in (50, 200, 1000):
        results.append(bench_smokers(people))
    path = write_report("inference", results)
    for r in results:
        line = f"{r['case']:<28} inference {r['inference']['median_s'] * 1000:9.1f} ms"  # type: ignore[index]
        if "ground_clauses_per_s" in r:
            line += f"   grounding {r['ground_clauses_per_s'] / 1e6:6.2f} M clauses/s"
        print(line)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
