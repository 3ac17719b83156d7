"""Strongly coupled friends & smokers: ``auto`` (tempering) against a converged reference.

    python benchmarks/bench_coupled.py         # N = 300, 1000: benchmarks/results/coupled.json
    python benchmarks/bench_coupled.py --people 300

The model of ``tests/inference/large_weights.py``: clausal weights 9 (Smokes => Cancer),
6.6 / 6.6 (friends smoke alike), unit -3 on Cancer; a random Friends graph of mean degree
5, Smokes observed for 30 %. Its large component has no hard factor and couplings of
weight 9 / 6.6: ``auto`` samples it by parallel tempering (before: by MC-SAT, whose chains
disagree with split-R-hat 46-53).

Reference: two independent long tempering runs (different seeds, 2 chains x 1000 kept
rounds, 200 burn-in each; elimination would need tables above 2^26 entries), averaged;
their mutual difference is reported as the reference's own error. Per N: ``auto``'s and
MC-SAT's mean and max absolute error against it, CPU time (``time.process_time``, warm),
the ladder, swap rates and R-hat. The baseline is ``auto`` before tempering, in the same
run: ``--baseline-src DIR`` (a ``src`` tree of the older version, e.g. ``git archive
b02eb7f src | tar -x -C DIR/..``) is put first on a child process's path; without it,
``BASELINE_CPU_S`` (measured so on b02eb7f, same machine, an earlier day's load).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1]))
from common import write_report
from tests.inference.large_weights import friends_smokers

from mlncla.inference import infer

QUERY = ["Smokes", "Cancer"]
# auto before tempering (MC-SAT on the large component), graph seed 0, seed 1: two runs
BASELINE_CPU_S = {300: (0.985, 0.938), 1000: (2.409, 2.210)}


BASELINE_SCRIPT = """
import json, sys, time
sys.path.insert(0, {tests!r})
from tests.inference.large_weights import friends_smokers
from mlncla.inference import infer
warm = friends_smokers(30, seed=0)
infer(*warm, query={query!r}, method="mcsat", samples=20, seed=1)
mln, evidence = friends_smokers({people}, seed={graph})
out = []
for seed in (1, 2):
    started = time.process_time()
    result = infer(mln, evidence, query={query!r}, seed=seed)
    out.append([time.process_time() - started, result.probabilities.tolist()])
print(json.dumps(out))
"""


def baseline(people: int, graph_seed: int, source: Path) -> list[tuple[float, np.ndarray]]:
    """``auto``'s CPU time and marginals with the older version in ``source``."""
    script = BASELINE_SCRIPT.format(
        tests=str(Path(__file__).parents[1]), query=QUERY, people=people, graph=graph_seed
    )
    env = {**os.environ, "PYTHONPATH": str(source)}
    done = subprocess.run(
        [sys.executable, "-c", script], check=True, capture_output=True, text=True, env=env
    )
    return [(cpu, np.array(p)) for cpu, p in json.loads(done.stdout.splitlines()[-1])]


def _cpu(function):  # type: ignore[no-untyped-def]
    started = time.process_time()
    result = function()
    return result, time.process_time() - started


def bench(people: int, source: Path | None, graph_seed: int = 0) -> dict[str, Any]:
    mln, evidence = friends_smokers(people, seed=graph_seed)
    references = []
    reference_cpu = 0.0
    for seed in (101, 202):
        run, cpu = _cpu(
            lambda seed=seed: infer(
                mln,
                evidence,
                query=QUERY,
                method="tempering",
                samples=2000,
                burn_in=200,
                chains=2,
                seed=seed,
            )
        )
        references.append(run)
        reference_cpu += cpu
    reference = (references[0].probabilities + references[1].probabilities) / 2
    between = np.abs(references[0].probabilities - references[1].probabilities)
    row: dict[str, Any] = {
        "people": people,
        "graph_seed": graph_seed,
        "atoms": len(reference),
        "largest_component": references[0].diagnostics.largest_component,
        "reference": {
            "cpu_s": round(reference_cpu, 2),
            "runs_mean_abs_difference": round(float(between.mean()), 5),
            "runs_max_abs_difference": round(float(between.max()), 4),
            "max_rhat": max(float(np.nanmax(r.diagnostics.rhat)) for r in references),
            "temperatures": [r.diagnostics.temperatures for r in references],
        },
    }
    if source is not None:
        before = baseline(people, graph_seed, source)
        row["baseline_auto_cpu_s"] = [round(cpu, 3) for cpu, _ in before]
        row["baseline_auto_mean_abs_error"] = [
            round(float(np.abs(p - reference).mean()), 5) for _, p in before
        ]
        row["baseline_source"] = str(source)
    else:
        row["baseline_auto_cpu_s"] = list(BASELINE_CPU_S.get(people, ()))
    for method in ("auto", "mcsat"):
        for seed in (1, 2):
            result, cpu = _cpu(
                lambda method=method, seed=seed: infer(
                    mln, evidence, query=QUERY, method=method, seed=seed
                )
            )
            error = np.abs(result.probabilities - reference)
            d = result.diagnostics.to_json()
            row[f"{method}_seed{seed}"] = {
                "mean_abs_error": round(float(error.mean()), 5),
                "max_abs_error": round(float(error.max()), 4),
                "cpu_s": round(cpu, 3),
                "samplers": d["samplers"],
                "temperatures": d["temperatures"],
                "swap_acceptance_min": d["swap_acceptance"],
                "max_rhat": d["max_rhat"],
                "warnings": len(d["warnings"]),  # type: ignore[arg-type]
            }
    before_cpu = row["baseline_auto_cpu_s"]
    if before_cpu:
        cpu = max(row[f"auto_seed{s}"]["cpu_s"] for s in (1, 2))
        row["auto_cpu_vs_baseline"] = round(cpu / float(np.mean(before_cpu)), 2)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--people", type=int, action="append")
    parser.add_argument("--baseline-src", type=Path, default=None, metavar="DIR")
    args = parser.parse_args()
    warm_mln, warm_evidence = friends_smokers(30, seed=0)  # compile the kernels first
    for method in ("tempering", "mcsat", "gibbs"):
        infer(warm_mln, warm_evidence, query=QUERY, method=method, samples=20, seed=1)
    rows = []
    for people in args.people or [300, 1000]:
        row = bench(people, args.baseline_src)
        rows.append(row)
        auto = [row[f"auto_seed{s}"] for s in (1, 2)]
        print(
            f"N={people}: reference runs differ by {row['reference']['runs_mean_abs_difference']}"
            f"; auto error {[a['mean_abs_error'] for a in auto]} (max "
            f"{[a['max_abs_error'] for a in auto]}), CPU {[a['cpu_s'] for a in auto]} s "
            f"(before {row['baseline_auto_cpu_s']}), {auto[0]['temperatures']} temperatures; "
            f"mcsat error {row['mcsat_seed1']['mean_abs_error']}",
            flush=True,
        )
        path = write_report("coupled", rows)  # after each N: a long run keeps what it did
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
