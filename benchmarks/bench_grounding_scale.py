"""Grounding cost against model size (issue: grounding that follows the evidence).

    python benchmarks/bench_grounding_scale.py          # writes results/grounding_scale.json
    python benchmarks/bench_grounding_scale.py 100 1000  # only these sizes

Friends & smokers in clausal form (Alchemy's benchmark model)::

    1.5 !Smokes(x) v Cancer(x)
    1.1 !Friends(x,y) v !Smokes(x) v Smokes(y)
    1.1 !Friends(x,y) v Smokes(x) v !Smokes(y)

with N people, a random symmetric friendship graph of mean degree 5 (2.5 N pairs, both
directions listed; Friends closed world, so 5 N of the N^2 atoms are true) and the smoking
of 30 % of the people observed (true or false with equal odds); query Smokes, Cancer. Each
size reports the ground clauses kept (per formula, and merged across formulas as Alchemy
does), the grounding time (median of a few runs after a warm-up), the peak memory traced
during one grounding, and kept clauses per second. Alchemy's figures (kept clauses, MRF
construction time) were measured on the same model and evidence sizes.
"""

from __future__ import annotations

import sys
import tracemalloc
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import timed, write_report

from mlncla.grounding import GroundingOptions, ground
from mlncla.model import Evidence
from mlncla.syntax import parse_database, parse_mln

SMOKERS = """Smokes(person)
Cancer(person)
Friends(person, person)
1.5 !Smokes(x) v Cancer(x)
1.1 !Friends(x, y) v !Smokes(x) v Smokes(y)
1.1 !Friends(x, y) v Smokes(x) v !Smokes(y)
"""
SIZES = (100, 300, 1000, 3000, 10_000)
ALCHEMY = {100: (426, 0.010), 1000: (3958, 0.140), 3000: (11758, 0.40)}
# mlncla before join grounding (full product of the domains): kept clauses, grounding s
PRODUCT_GROUNDING = {100: (804, 0.003), 1000: (7451, 0.178), 3000: (22739, 1.76)}
TARGET_S = {3000: 0.4}


def smokers_evidence(people: int, seed: int = 0) -> str:
    """Random symmetric friendships (mean degree 5) and 30 % observed smokers."""
    rng = np.random.default_rng(seed)
    pairs: set[tuple[int, int]] = set()
    while len(pairs) < people * 5 // 2:
        a, b = (int(v) for v in rng.integers(people, size=2))
        if a != b:
            pairs.add((min(a, b), max(a, b)))
    lines = []
    for a, b in sorted(pairs):
        lines.append(f"Friends(P{a}, P{b})")
        lines.append(f"Friends(P{b}, P{a})")
    observed = rng.random(people) < 0.3
    smokes = rng.random(people) < 0.5
    for p in np.flatnonzero(observed).tolist():
        lines.append(f"{'' if smokes[p] else '!'}Smokes(P{p})")
    return "\n".join(lines) + "\n"


def bench(people: int) -> dict[str, Any]:
    mln = parse_mln(SMOKERS)
    database = parse_database(smokers_evidence(people))
    evidence = Evidence.from_databases(mln.signature, [database], query=["Smokes", "Cancer"])
    merged_options = GroundingOptions(merge_formulas=True)
    network = ground(mln, evidence)
    merged = ground(mln, evidence, merged_options)
    repeat = 9 if people <= 3000 else 5
    timing = timed(lambda: ground(mln, evidence), repeat=repeat)
    merged_timing = timed(lambda: ground(mln, evidence, merged_options), repeat=repeat)
    tracemalloc.start()
    ground(mln, evidence)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    friends = evidence.index.span_of("Friends")
    row: dict[str, Any] = {
        "case": f"friends-smokers-{people}",
        "people": people,
        "true_friends_atoms": int(
            np.count_nonzero(evidence.values[friends.start : friends.stop] == 1)
        ),
        "ground_clauses_kept": network.clause_count,
        "ground_clauses_kept_merged": merged.clause_count,
        "grounding": timing,
        "grounding_merged": merged_timing,
        "kept_clauses_per_s": network.clause_count / timing["median_s"],
        "peak_memory_mb": peak / 2**20,
        "evidence_array_mb": evidence.values.nbytes / 2**20,
    }
    if people in ALCHEMY:
        row["alchemy_clauses"], row["alchemy_mrf_s"] = ALCHEMY[people]
    if people in PRODUCT_GROUNDING:
        row["before_clauses"], row["before_s"] = PRODUCT_GROUNDING[people]
    if people in TARGET_S:
        row["target_s"] = TARGET_S[people]
    return row


def main() -> None:
    sizes = tuple(int(a) for a in sys.argv[1:]) or SIZES
    results = []
    for people in sizes:
        row = bench(people)
        results.append(row)
        print(
            f"N={people:>6}  kept {row['ground_clauses_kept']:>8,} "
            f"(merged {row['ground_clauses_kept_merged']:>8,})  "
            f"{row['grounding']['median_s'] * 1000:8.1f} ms "
            f"(merged {row['grounding_merged']['median_s'] * 1000:8.1f} ms)  "
            f"{row['kept_clauses_per_s'] / 1e3:8.1f} k clauses/s  "
            f"peak {row['peak_memory_mb']:7.1f} MB"
        )
    if len(sizes) == len(SIZES):
        print(f"wrote {write_report('grounding_scale', results)}")


if __name__ == "__main__":
    main()
