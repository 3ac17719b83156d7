"""Weight learning at scale: synthetic affordance objects, time, peak memory, convergence.

Each measurement runs in a fresh process (the peak resident memory of that process is
what a user would see, imports included): generative learning (weighted PLL, L-BFGS,
unit clauses) on 500 / 1,000 / 2,000 synthetic objects, and discriminative learning
(exact CLL, PSCG) on 2,000 and 20,000. Synthetic objects copy a random training object of
the bundled data with 10 % of its property atoms changed (``ObjectDataset.synthetic``).

    python benchmarks/bench_learning_scale.py            # writes results/learning_scale.json
"""

from __future__ import annotations

import json
import subprocess
import sys

from common import write_report

CASES = [
    ("generative", 500),
    ("generative", 1000),
    ("generative", 2000),
    ("discriminative", 2000),
    ("discriminative", 20000),
]

CHILD = """
import json, resource, sys, time
import numpy as np
from mlncla.datasets import load_zhu2014
from mlncla.learning import learn_weights
method, count = sys.argv[1], int(sys.argv[2])
data = load_zhu2014()
db = data.synthetic(count, seed=0)
started = time.perf_counter()
result = learn_weights(
    data.mln, [db], method=method,
    query=[data.query] if method == "discriminative" else [],
    add_units=method == "generative",
)
seconds = time.perf_counter() - started
print(json.dumps({
    "method": method, "objects": count, "atoms_in_database": len(db),
    "formulas": len(result.mln), "learn_s": seconds,
    "iterations": result.iterations, "converged": result.converged,
    "max_abs_gradient": result.gradient_norm,
    "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
}))
"""


def main() -> None:
    rows = []
    for method, count in CASES:
        output = subprocess.run(
            [sys.executable, "-c", CHILD, method, str(count)],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        row = json.loads(output.strip().splitlines()[-1])
        rows.append(row)
        print(
            f"{method:>14} {count:>6,} objects: {row['learn_s']:7.2f} s, "
            f"{row['iterations']:4d} iterations, converged {row['converged']}, "
            f"peak {row['peak_rss_mib']:.0f} MiB"
        )
    print(f"wrote {write_report('learning_scale', rows)}")


if __name__ == "__main__":
    main()
