"""Structure learning (Kok & Domingos beam search) on the affordance data and on a planted rule.

    python benchmarks/bench_structure.py      # writes benchmarks/results/structure.json
    python benchmarks/bench_structure.py discriminative   # that case only:
                                              # benchmarks/results/structure_discriminative.json

Discriminative: ``learn_structure(..., query=["HasAffordance"], discriminative=True)`` from
the declarations of affordance.mln only (its formulas stripped), on train.db; the learned
templates, test ROC AUC, CPU time (``time.process_time``, every thread of the process) and
wall time, against the hand-written five templates with discriminative weights.

Affordance: the five predicates of the bundled MLN and no formulas, learned from the 40
training objects; search time, clauses found (and how many relate a property to an
affordance), and the ROC AUC on the 330 (object, affordance) pairs of the 22 test objects,
with the search's own (generative) weights and with the found clauses' weights re-learned
discriminatively. Planted rule: exact samples of ``A(x) ^ R(x,y) => B(y)`` (weight 2,
100 people x 100 items, see tests/structure/planted.py): how often the rule (or an equivalent
clause: each theta-subsumes the other) is found from unit clauses alone, its weight, and
the weights of the other clauses added.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1]))
from common import write_report
from tests.structure.planted import MODEL, PLANTED, sample_world

from mlncla.datasets import dataset_path
from mlncla.experiments import roc_auc
from mlncla.inference import infer
from mlncla.learning import learn_weights
from mlncla.model import MLN
from mlncla.structure import StructureResult, learn_structure
from mlncla.structure.clauses import Clause
from mlncla.syntax import load_database, load_evidence, load_mln, parse_mln

PROPERTIES = {"IsA", "HasVisualAttribute", "HasWeight", "HasSize"}
AFFORDANCE_RUNS: list[tuple[str, dict[str, Any]]] = [
    ("Alchemy defaults", {}),
    ("defaults, PLL of HasAffordance only (-ne)", {"query": ["HasAffordance"]}),
    (
        "PLL of HasAffordance only, penalty 0.001, at most 2 literals",
        {"query": ["HasAffordance"], "penalty": 0.001, "max_literals": 2},
    ),
    ("penalty 0.001, at most 2 literals", {"penalty": 0.001, "max_literals": 2}),
    (
        "PLL of HasAffordance only, penalty 0.0001, at most 2 literals",
        {"query": ["HasAffordance"], "penalty": 0.0001, "max_literals": 2},
    ),
]
PLANTED_SEEDS = 10
DISCRIMINATIVE_SEEDS = (0, 1, 2)  # the seed shuffles the held-out folds
PLANTED_DEFAULT_SEEDS = 3


def _auc(mln: MLN, data: Path, truth: set[str]) -> tuple[float, int]:
    evidence = load_evidence(mln, [data / "test.db"], query=["HasAffordance"])
    result = infer(mln, evidence, query=["HasAffordance"])
    names = result.names()
    return roc_auc([n in truth for n in names], result.probabilities), int(
        result.diagnostics.largest_component
    )


def _clauses(result: StructureResult) -> list[Clause]:
    added = result.mln.templates[len(result.mln.templates) - len(result.clauses) :]
    return [c for t in added if (c := Clause.from_formula(t.formula)) is not None]


def affordance() -> list[dict[str, Any]]:
    data = dataset_path("zhu2014")
    bare = load_mln(data / "affordance.mln")
    mln = MLN.from_templates(bare.signature, [])
    train = load_database(data / "train.db")
    truth = {
        f"{lit.predicate}({','.join(lit.args)})"
        for lit in load_database(data / "test_truth.db").literals
    }
    rows = []
    for name, options in AFFORDANCE_RUNS:
        started = time.perf_counter()
        result = learn_structure(mln, [train], **options)
        elapsed = time.perf_counter() - started
        predicates = [{lit.predicate for lit in c.literals} for c in _clauses(result)]
        property_affordance = sum(1 for p in predicates if "HasAffordance" in p and p & PROPERTIES)
        auc, largest = _auc(result.mln, data, truth)
        relearned = learn_weights(
            result.mln, [train], method="discriminative", query=["HasAffordance"]
        )
        auc_cll, _ = _auc(relearned.mln, data, truth)
        rows.append(
            {
                "case": "affordance",
                "run": name,
                "options": {k: v for k, v in options.items()},
                "objects": 40,
                "search_s": elapsed,
                "clauses": len(result.clauses),
                "property_affordance_clauses": property_affordance,
                "pruned": len(result.pruned),
                "beam_searches": result.iterations,
                "candidates_screened": result.candidates,
                "candidates_rescored": result.evaluations,
                "families_grounded": result.groundings,
                "score": [result.initial_score, result.score],
                "test_auc": auc,
                "test_auc_discriminative_weights": auc_cll,
                "largest_test_component": largest,
                "top_clauses": [
                    {"formula": c.formula, "gain": c.gain, "weight": c.weight}
                    for c in sorted(result.clauses, key=lambda c: -c.gain)[:10]
                ],
            }
        )
        print(
            f"affordance  {name:<62} {elapsed:6.2f} s  {len(result.clauses):3d} clauses "
            f"({property_affordance} property->affordance)  test AUC {auc:.4f} "
            f"(discriminative weights {auc_cll:.4f})"
        )
    return rows


def planted() -> list[dict[str, Any]]:
    mln = parse_mln(MODEL)
    target = Clause.from_formula(parse_mln(MODEL + PLANTED + "\n").templates[0].formula)
    assert target is not None
    target = target.canonical()
    rows = []
    for name, options, seeds in (
        (
            "at most 3 literals, 2 variables",
            {"max_literals": 3, "max_variables": 2},
            PLANTED_SEEDS,
        ),
        ("Alchemy defaults", {}, PLANTED_DEFAULT_SEEDS),
    ):
        found, first, weights, others, times = 0, 0, [], [], []
        for seed in range(seeds):
            database = sample_world(np.random.default_rng(1000 + seed))
            started = time.perf_counter()
            result = learn_structure(mln, [database], **options)
            times.append(time.perf_counter() - started)
            clauses = [c.canonical() for c in _clauses(result)]
            hits = [i for i, c in enumerate(clauses) if c.equivalent(target)]
            found += bool(hits)
            first += bool(hits) and hits[0] == 0
            weights += [result.clauses[i].weight for i in hits]
            others += [
                {"formula": c.formula, "gain": c.gain, "weight": c.weight}
                for i, c in enumerate(result.clauses)
                if i not in hits
            ]
        rows.append(
            {
                "case": "planted",
                "run": name,
                "options": options,
                "seeds": seeds,
                "found": found,
                "found_first": first,
                "planted_weight": {"true": 2.0, "learned": weights},
                "other_clauses": others,
                "search_s": {"median": float(np.median(times)), "max": float(np.max(times))},
            }
        )
        spurious = max((abs(o["weight"]) for o in others), default=0.0)
        print(
            f"planted     {name:<62} found {found}/{seeds} ({first} first), weight "
            f"{np.mean(weights):.2f} +- {np.std(weights):.2f}, {len(others)} other clauses "
            f"(max |weight| {spurious:.2f}), median {np.median(times):.2f} s"
        )
    return rows


def discriminative() -> list[dict[str, Any]]:
    data = dataset_path("zhu2014")
    text = (data / "affordance.mln").read_text()
    declarations = "\n".join(line for line in text.splitlines() if "=>" not in line)
    mln = parse_mln(declarations)
    train = load_database(data / "train.db")
    truth = {
        f"{lit.predicate}({','.join(lit.args)})"
        for lit in load_database(data / "test_truth.db").literals
    }
    hand = learn_weights(
        load_mln(data / "affordance.mln"), [train], method="discriminative", query=["HasAffordance"]
    )
    hand_auc, _ = _auc(hand.mln, data, truth)
    rows = []
    for seed in DISCRIMINATIVE_SEEDS:
        started, cpu = time.perf_counter(), time.process_time()
        result = learn_structure(
            mln, [train], query=["HasAffordance"], discriminative=True, seed=seed
        )
        cpu, wall = time.process_time() - cpu, time.perf_counter() - started
        auc, largest = _auc(result.mln, data, truth)
        print(
            f"discriminative seed {seed}  {len(result.clauses)} templates "
            f"({len(result.mln)} formulas)  test AUC {auc:.4f} (hand-written {hand_auc:.4f})  "
            f"{cpu:.1f} s CPU, {wall:.1f} s wall"
        )
        for clause in result.clauses:
            print(f"    {clause.gain:8.2f}  {clause.formulas:5d} formulas  {clause.formula}")
        rows.append(
            {
                "case": "affordance, discriminative",
                "options": f"query HasAffordance, discriminative, 5 folds, seed {seed}",
                "seed": seed,
                "objects": 40,
                "cpu_s": cpu,
                "wall_s": wall,
                "templates": [
                    {
                        "formula": c.formula,
                        "formulas": c.formulas,
                        "held_out_gain": c.gain,
                        "largest_weight": c.weight,
                    }
                    for c in result.clauses
                ],
                "formulas": len(result.mln),
                "held_out_cll": [result.initial_score, result.score],
                "rounds": result.iterations,
                "candidates_screened": result.candidates,
                "candidates_held_out_scored": result.evaluations,
                "families_grounded": result.groundings,
                "test_auc": auc,
                "hand_written_test_auc": hand_auc,
                "largest_test_component": largest,
            }
        )
    return rows


def main() -> None:
    if sys.argv[1:] == ["discriminative"]:
        print(f"wrote {write_report('structure_discriminative', discriminative())}")
        return
    results = affordance() + discriminative() + planted()
    print(f"wrote {write_report('structure', results)}")


if __name__ == "__main__":
    main()
