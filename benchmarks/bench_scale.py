"""Inference at scale: friends & smokers from 100 to 10,000 people, every method against a
long multi-chain reference, and the whole ``mlncla infer`` process at N = 3000.

    python benchmarks/bench_scale.py              # writes results/scale.json (about 10 min)
    python benchmarks/bench_scale.py 100 1000     # only these sizes

The model and evidence are those of ``bench_grounding_scale.py`` (clausal friends &
smokers, weights 1.5 / 1.1 / 1.1, mean degree 5, 30 % of the smokers observed; query
Smokes, Cancer). For each size: grounding (kept clauses, time), then ``auto``, ``mcsat``
and ``gibbs`` with 100 burn-in + 1000 samples (the defaults: 4 chains), each with its wall
time, traced peak memory and mean absolute error against the reference -- mlncla's Gibbs
sampler, 8 chains of 5,000 sweeps after 1,000 burn-in, with its own split-R-hat. Alchemy
2.0's figures on the same sizes are quoted from measurements made with the same generator
parameters (not rerun here).
"""

from __future__ import annotations

import sys
import tempfile
import time
import tracemalloc
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_grounding_scale import SMOKERS, smokers_evidence
from common import run_process, write_report

from mlncla.grounding import ground
from mlncla.inference import infer
from mlncla.model import Evidence
from mlncla.syntax import parse_database, parse_mln

SIZES = (100, 300, 1000, 3000, 10_000)
QUERY = ["Smokes", "Cancer"]
METHODS = ("auto", "mcsat", "gibbs")
MCSAT_MAX_PEOPLE = 10_000  # every size (a bound, should MC-SAT ever be too slow to run)
# Alchemy 2.0, MC-SAT 100 burn-in + 1000 samples: whole-process CPU seconds and mean
# absolute error against a long reference run.
ALCHEMY = {100: {"error": 0.017}, 1000: {"error": 0.122}, 3000: {"error": 0.173, "cpu_s": 7.6}}


def _reference(mln: Any, evidence: Evidence) -> tuple[np.ndarray, float, float]:  # type: ignore[type-arg]
    started = time.perf_counter()
    result = infer(
        mln,
        evidence,
        query=QUERY,
        method="gibbs",
        chains=8,
        samples=8 * 5000,
        burn_in=1000,
        seed=12345,
    )
    rhat = result.diagnostics.rhat
    finite = rhat[np.isfinite(rhat)]
    return (
        result.probabilities,
        float(finite.max()) if len(finite) else 1.0,
        (time.perf_counter() - started),
    )


def _whole_process(people: int) -> dict[str, float]:
    """CPU and wall time of ``mlncla infer`` in a fresh process (twice: the first may
    compile kernels if the cache is cold)."""
    with tempfile.TemporaryDirectory() as folder:
        model = Path(folder) / "smokers.mln"
        data = Path(folder) / "smokers.db"
        model.write_text(SMOKERS)
        data.write_text(smokers_evidence(people))
        command = [
            str(Path(sys.executable).parent / "mlncla"), "infer", str(model), "-e", str(data),
            "-q", ",".join(QUERY), "--seed", "1", "-o", str(Path(folder) / "out.result"),
        ]  # fmt: skip
        runs = [run_process(command) for _ in range(2)]
    return {"first": runs[0], "second": runs[1]}  # type: ignore[dict-item]


def bench(people: int) -> dict[str, Any]:
    mln = parse_mln(SMOKERS)
    database = parse_database(smokers_evidence(people))
    evidence = Evidence.from_databases(mln.signature, [database], query=QUERY)
    started = time.perf_counter()
    network = ground(mln, evidence)
    grounding_s = time.perf_counter() - started
    reference, reference_rhat, reference_s = _reference(mln, evidence)
    row: dict[str, Any] = {
        "people": people,
        "ground_clauses": network.clause_count,
        "grounding_s": grounding_s,
        "query_atoms": len(reference),
        "reference": {"max_rhat": reference_rhat, "wall_s": reference_s},
        "methods": {},
        "alchemy": ALCHEMY.get(people),
    }
    for method in METHODS:
        if method == "mcsat" and people > MCSAT_MAX_PEOPLE:
            row["methods"][method] = {"skipped": f"not run above {MCSAT_MAX_PEOPLE} people"}
            continue
        tracemalloc.start()
        started = time.perf_counter()
        result = infer(mln, evidence, query=QUERY, method=method, seed=1)
        seconds = time.perf_counter() - started
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        shown = result.displayed_probabilities()
        row["methods"][method] = {
            "wall_s": seconds,
            "peak_traced_mib": peak / 2**20,
            "mean_abs_error": float(np.mean(np.abs(result.probabilities - reference))),
            "max_abs_error": float(np.max(np.abs(result.probabilities - reference))),
            "printed_as_0_or_1": int(np.sum((shown == 0.0) | (shown == 1.0))),
            "samplers": dict(result.diagnostics.samplers),
            "warnings": len(result.diagnostics.warnings),
        }
    if people == 3000:
        row["whole_process"] = _whole_process(people)
    return row


def _warm_up() -> None:
    """Load (or, after a change, compile) every sampler kernel before anything is timed:
    the whole-process figure counts start-up; the per-method figures are steady state."""
    mln = parse_mln(SMOKERS)
    evidence = Evidence.from_databases(mln.signature, [parse_database(smokers_evidence(30))])
    for method in METHODS:
        infer(mln, evidence, query=QUERY, method=method, samples=20, burn_in=2, seed=0)


def main() -> None:
    sizes = [int(a) for a in sys.argv[1:]] or list(SIZES)
    _warm_up()
    rows = []
    for people in sizes:
        row = bench(people)
        rows.append(row)
        errors = ", ".join(
            f"{m} {v['mean_abs_error']:.4f} ({v['wall_s']:.2f} s)"
            for m, v in row["methods"].items()
            if "skipped" not in v
        )
        print(
            f"N={people:>6,}: {row['ground_clauses']:>7,} clauses in {row['grounding_s']:.3f} s; "
            f"reference R-hat {row['reference']['max_rhat']:.3f}; error {errors}"
        )
        if "whole_process" in row:
            print(f"  whole process: {row['whole_process']}")
    print(f"wrote {write_report('scale', rows)}")


if __name__ == "__main__":
    main()
