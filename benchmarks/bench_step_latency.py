"""Learning-step latency in a service worker: the median and the tail of a stream of steps.

    python benchmarks/bench_step_latency.py                      # current source only
    python benchmarks/bench_step_latency.py --baseline-src DIR   # and DIR/mlncla, paired

A service worker (:func:`mlncla.service.worker.run`, started as the pool starts it) is
sent ``--steps`` learning steps of 5 new synthetic objects each (the scale study's
resampled objects, built before the worker starts so that the parent holds them, not the
worker) on a ``laplace`` knowledge base of the affordance model; each step's latency is
measured from the parent (pipe round trip: the step's computation and its SQLite
transaction). Reported: median, p90, p99 and max of the steps after the first, and how
many of them took more than twice the median: the tail that the cyclic collector's full
runs make when they scan every object the worker's imports made (about 0.1 s each).

With ``--baseline-src`` the same stream runs with that source tree first on the path (for
instance ``git archive <rev> src | tar -x -C DIR/..``), alternated with the current one
over ``--rounds`` rounds. Writes ``benchmarks/results/step_latency.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).parent))
from common import write_report

SRC = Path(__file__).resolve().parents[1] / "src"

CHILD = r"""
import json, multiprocessing, sys, tempfile, time
from pathlib import Path
import numpy as np
from mlncla.experiments.common import dataset
from mlncla.experiments.scale import resample_objects
from mlncla.knowledge import LearnerConfig
from mlncla.service import worker
from mlncla.service.schemas import LearnRequest
from mlncla.store import KnowledgeBase, StoreOptions

steps = int(sys.argv[1])
data = dataset(15)
texts = []
for i in range(steps):
    objects = resample_objects(data, 5, seed=i, prefix=f"R{i}x")
    atoms = [f"{l.predicate}({', '.join(l.args)})" for db in objects for l in db.literals]
    texts.append("\n".join(atoms))
path = Path(tempfile.mkdtemp()) / "robot.kb"
config = LearnerConfig(strategy="laplace", query=(data.query,))
KnowledgeBase.create(path, data.mln, config).close()
methods = multiprocessing.get_all_start_methods()
context = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
parent, child = context.Pipe()
process = context.Process(target=worker.run, args=(child, path, StoreOptions()), daemon=True)
process.start()
child.close()
assert parent.recv()[0] == "ready"
times = []
for text in texts:
    started = time.perf_counter()
    parent.send(worker.LearnTask(LearnRequest(evidence=text)))
    reply = parent.recv()
    times.append(time.perf_counter() - started)
    assert reply[0] == "ok", reply
parent.close()
process.join(10)
t = np.array(times[1:])
median = float(np.median(t))
print(json.dumps({
    "steps": len(t), "median_s": median, "p90_s": float(np.quantile(t, 0.9)),
    "p99_s": float(np.quantile(t, 0.99)), "max_s": float(t.max()),
    "over_twice_median": int((t > 2 * median).sum()),
}))
"""


def _stream(src: Path, steps: int) -> dict[str, Any]:
    env = {**os.environ, "PYTHONPATH": str(src)}
    done = subprocess.run(
        [sys.executable, "-c", CHILD, str(steps)],
        env=env,
        check=True,
        capture_output=True,
        text=True,
    )
    result: dict[str, Any] = json.loads(done.stdout.strip().splitlines()[-1])
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--baseline-src", type=Path, default=None, metavar="DIR")
    args = parser.parse_args()
    trees = [("current", SRC)]
    if args.baseline_src is not None:
        trees.append(("baseline", args.baseline_src.resolve()))
    results = []
    for round_number in range(args.rounds):
        for name, src in trees:
            row = {"source": name, "round": round_number, **_stream(src, args.steps)}
            results.append(row)
            print(
                f"{name:8s} median {row['median_s'] * 1000:5.1f} ms  p99 "
                f"{row['p99_s'] * 1000:5.1f} ms  max {row['max_s'] * 1000:5.1f} ms  "
                f"> 2x median: {row['over_twice_median']}"
            )
    print(f"wrote {write_report('step_latency', results)}")


if __name__ == "__main__":
    main()
