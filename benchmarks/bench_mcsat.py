"""MC-SAT accuracy on the large-weight friends & smokers reproducer (issue: wrong MC-SAT).

    python benchmarks/bench_mcsat.py      # writes benchmarks/results/mcsat.json

N = 100 people, a random symmetric Friends graph of mean degree 5, Smokes observed for
30 % of them; clausal weights 9 / 6.6 / 6.6 / -3 (``tests/inference/large_weights.py``);
query Smokes, Cancer; each method with the defaults (100 burn-in + 1000 samples, 4
chains). Reference: exact enumeration on components of at most 20 atoms, and on the
larger ones 8 Gibbs chains from random starts, long; a graph counts as *resolved* only if
those chains agree (split-R-hat < 1.05). On an unresolved graph no sampler is known to be
right; what matters there is that the samplers say so (a convergence warning).

Per graph and method: mean and max absolute error against the reference, atoms printed
as exactly 0 or 1 although their log-odds are finite, warnings, wall time. Plus the peak
memory (tracemalloc) of a 10,000-sample MC-SAT run.
"""

from __future__ import annotations

import argparse
import sys
import time
import tracemalloc
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1]))
from common import write_report
from tests.inference.large_weights import friends_smokers

from mlncla.grounding import find_components, ground
from mlncla.inference import infer
from mlncla.inference.algorithms import SamplerOptions, run_gibbs
from mlncla.inference.exact import solve_exact
from mlncla.inference.subnetwork import select_components

QUERY = ["Smokes", "Cancer"]


def reference(mln, evidence, sweeps: int) -> tuple[np.ndarray, float, Any]:  # type: ignore[no-untyped-def]
    """Per query atom: exact on small components, long multi-chain Gibbs on large ones."""
    network = ground(mln, evidence)
    components = find_components(network)
    by_variable = np.full(len(components.variables), np.nan)
    small = components.sizes <= 20
    exact = select_components(network, components, np.flatnonzero(small), network.mln.weights)
    by_variable[exact.variables] = solve_exact(exact).marginals
    large = select_components(network, components, np.flatnonzero(~small), network.mln.weights)
    rhat = 1.0
    if large.n_variables:
        options = SamplerOptions(
            samples=8 * sweeps, burn_in=2000, seed=2024, chains=8, keep_chain=False
        )
        solution = run_gibbs(large, options)
        by_variable[large.variables] = solution.marginals
        assert solution.rhat is not None
        rhat = float(solution.rhat.max())
    return by_variable, rhat, components


def bench_graph(people: int, graph_seed: int, sweeps: int) -> dict[str, Any]:
    mln, evidence = friends_smokers(people, seed=graph_seed)
    started = time.perf_counter()
    by_variable, reference_rhat, _ = reference(mln, evidence, sweeps)
    row: dict[str, Any] = {
        "people": people,
        "graph_seed": graph_seed,
        "reference_rhat": round(reference_rhat, 4),
        "resolved": reference_rhat < 1.05,
        "reference_s": round(time.perf_counter() - started, 1),
    }
    for method in ("mcsat", "gibbs", "auto"):
        start = time.perf_counter()
        result = infer(mln, evidence, query=QUERY, method=method, seed=1)
        elapsed = time.perf_counter() - start
        truth = by_variable[result.components.variable_of(result.atoms)]
        error = np.abs(result.probabilities - truth)
        assert result.log_odds is not None
        shown = result.displayed_probabilities()
        certain = np.isfinite(result.log_odds) & ((shown == 0) | (shown == 1))
        row[method] = {
            "mean_abs_error": round(float(error.mean()), 5),
            "max_abs_error": round(float(error.max()), 4),
            "printed_0_or_1_with_finite_log_odds": int(certain.sum()),
            "warnings": len(result.diagnostics.warnings),
            "samplers": result.diagnostics.samplers,
            "time_s": round(elapsed, 3),
        }
    row["atoms"] = len(result.atoms)
    row["largest_component"] = result.diagnostics.largest_component
    return row


def peak_memory(people: int, samples: int) -> dict[str, Any]:
    mln, evidence = friends_smokers(people, seed=0)
    infer(mln, evidence, query=QUERY, method="mcsat", samples=10, seed=1)  # compile first
    tracemalloc.start()
    start = time.perf_counter()
    infer(mln, evidence, query=QUERY, method="mcsat", samples=samples, seed=1)
    elapsed = time.perf_counter() - start
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return {
        "people": people,
        "samples": samples,
        "peak_mib": round(peak / 2**20, 1),
        "time_s": round(elapsed, 2),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--people", type=int, default=100)
    parser.add_argument("--graphs", type=int, default=3, help="graph seeds 0..GRAPHS-1")
    parser.add_argument("--sweeps", type=int, default=10_000, help="reference sweeps per chain")
    args = parser.parse_args()
    rows = [bench_graph(args.people, seed, args.sweeps) for seed in range(args.graphs)]
    for row in rows:
        print(
            f"graph {row['graph_seed']}: reference R-hat {row['reference_rhat']:.3f}; "
            + "; ".join(
                f"{m} error {row[m]['mean_abs_error']:.4f} ({row[m]['time_s']:.2f} s, "
                f"{row[m]['warnings']} warnings)"
                for m in ("mcsat", "gibbs", "auto")
            )
        )
    memory = peak_memory(args.people, 10_000)
    print(f"10,000-sample MC-SAT run: peak {memory['peak_mib']} MiB, {memory['time_s']} s")
    path = write_report("mcsat", [*rows, {"memory": memory}])
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
