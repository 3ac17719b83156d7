"""Peak memory of generative learning on a relational dataset of UW-CSE's size.

    python benchmarks/bench_relational_memory.py            # writes results/relational_memory.json
    python benchmarks/bench_relational_memory.py --shape small
    python benchmarks/bench_relational_memory.py --paired /path/to/previous/src --repeats 5

The dataset is :mod:`relational_data`'s (``--shape uwcse``, its :class:`~relational_data.Shape`
defaults: 1,295 constants, 22 predicates, 41 clauses of up to three variables). ``mlncla learn
-g`` runs in a child process whose peak resident memory, CPU and wall seconds come from
``os.wait4``; its address space is capped at ``--limit-gib`` (default 8) so that a run that
would need more fails with an out-of-memory error instead of taking the machine down, and is
reported as such. The target is 1 GiB.

``--shape small`` (:data:`SMALL`, 252 constants) fits in memory both ways: it learns with the
streamed flip deltas (the default) and with the in-memory network twin
(``LearningOptions(pll_flips="network")``), each in its own child, and reports the largest
difference of the learned weights. ``--paired SRC`` runs the same command with the
previous commit's ``src`` folder on ``PYTHONPATH`` (same interpreter and packages) in turn
with this one, ``--repeats`` times, for paired figures (its learning options are its
defaults).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).parent))
from common import write_report
from relational_data import Shape, relational_dataset

TARGET_MIB = 1024
SMALL = Shape(professors=15, students=75, courses=30, titles=90, projects=15, quarters=6,
              years=6, areas=4)  # fmt: skip
SHAPES = {"uwcse": Shape(), "small": SMALL}
# learn_weights as `mlncla learn -g` calls it, writing the learned weights in full precision
CHILD = """
import json, sys
from mlncla.learning import learn_weights
from mlncla.syntax import load_database, load_mln
model, database, flips, out = sys.argv[1:5]
extra = {} if flips == "default" else {"pll_flips": flips}
result = learn_weights(load_mln(model), [load_database(database)], method="generative", **extra)
with open(out, "w") as handle:
    json.dump([float(w) for w in result.mln.weights], handle)
"""


def _run(command: list[str], limit_bytes: int, env: dict[str, str] | None = None) -> dict[str, Any]:
    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))

    started = time.perf_counter()
    process = subprocess.Popen(
        command,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        preexec_fn=cap,
        env={**os.environ, **(env or {})},
    )
    assert process.stderr is not None
    error = process.stderr.read().decode(errors="replace")
    _, status, usage = os.wait4(process.pid, 0)
    return {
        "exit_status": os.waitstatus_to_exitcode(status),
        "message": error.strip().splitlines()[-1] if error.strip() else "",
        "cpu_s": usage.ru_utime + usage.ru_stime,
        "wall_s": time.perf_counter() - started,
        "peak_mib": usage.ru_maxrss / 1024,
        "limit_gib": limit_bytes / 2**30,
        "target_mib": TARGET_MIB,
        "load_average": os.getloadavg()[0],
    }


def _learn(
    source: str | None, model: Path, evidence: Path, out: Path, limit: int
) -> dict[str, Any]:
    command = [sys.executable, "-m", "mlncla", "learn", str(model), "-t", str(evidence), "-g",
               "-o", str(out)]  # fmt: skip
    # the previous commit's tree is only read: no bytecode written into it
    env = {"PYTHONPATH": source, "PYTHONDONTWRITEBYTECODE": "1"} if source else None
    row = {"command": " ".join(command), **_run(command, limit, env)}
    if row["exit_status"] == 0:
        row["weights"] = _weights(out)
    return row


def _weights(learned: Path) -> dict[str, float]:
    """Formula text -> learned weight, from a learned .mln (weight first on each line)."""
    found = {}
    for line in learned.read_text().splitlines():
        head, _, rest = line.partition(" ")
        try:
            found[rest] = float(head)
        except ValueError:
            continue
    return found


def _twins(python: str, model: Path, evidence: Path, folder: Path, limit: int) -> list[Any]:
    """The learned weights with each way of building the flip deltas, in its own child."""
    rows = []
    for flips in ("streamed", "network"):
        out = folder / f"{flips}.json"
        command = [python, "-c", CHILD, str(model), str(evidence), flips, str(out)]
        row = {"case": f"learn_weights(pll_flips={flips!r})", **_run(command, limit)}
        if row["exit_status"] == 0:
            row["weights"] = json.loads(out.read_text())
        rows.append(row)
    return rows


def _medians(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per case, the median CPU, wall and peak memory of its runs."""
    out = []
    for case in dict.fromkeys(r["case"] for r in rows):
        runs = [r for r in rows if r["case"] == case]
        out.append(
            {
                "case": f"{case}, median of {len(runs)}",
                **{
                    key: statistics.median(r[key] for r in runs)
                    for key in ("cpu_s", "wall_s", "peak_mib", "load_average")
                },
                "exit_statuses": sorted({r["exit_status"] for r in runs}),
            }
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--shape", choices=sorted(SHAPES), default="uwcse")
    parser.add_argument("--limit-gib", type=float, default=8.0, help="address-space cap")
    parser.add_argument("--paired", metavar="SRC", help="also run this src folder, in turn")
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument(
        "--no-twins", dest="twins", action="store_false", help="small: skip the twin comparison"
    )
    options = parser.parse_args()
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
    shape = SHAPES[options.shape]
    limit = int(options.limit_gib * 2**30)
    installations: list[tuple[str, str | None]] = [("this", None)]
    if options.paired:
        installations.insert(0, ("base", str(Path(options.paired).resolve())))
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        model_text, evidence_text = relational_dataset(shape)
        model, evidence = folder / "uwcse.mln", folder / "uwcse.db"
        model.write_text(model_text)
        evidence.write_text(evidence_text)
        common = {
            "shape_name": options.shape,
            "shape": asdict(shape),
            "constants": shape.constants,
            "evidence_lines": evidence_text.count("\n"),
        }
        for repeat in range(options.repeats):
            for which, source in installations:
                row = _learn(source, model, evidence, folder / "out.mln", limit)
                rows.append({"case": f"learn -g ({which})", "repeat": repeat, **common, **row})
        learned = [r for r in rows[-len(installations) :] if "weights" in r]
        if len(learned) == 2:  # the same formulas, learned by the two installations
            first, second = learned[0]["weights"], learned[1]["weights"]
            learned[1]["max_abs_weight_difference_to_base"] = max(
                abs(first[f] - second[f]) for f in first
            )
        if options.shape == "small" and options.twins:
            twins = _twins(sys.executable, model, evidence, folder, limit)
            if all(t["exit_status"] == 0 for t in twins):
                pairs = zip(twins[0]["weights"], twins[1]["weights"], strict=True)
                twins[0]["max_abs_weight_difference"] = max(abs(a - b) for a, b in pairs)
            rows += [{**common, **t} for t in twins]
    rows += _medians(rows)
    for row in rows:
        shown = {k: v for k, v in row.items() if k not in ("shape", "weights", "command")}
        print({k: round(v, 3) if isinstance(v, float) else v for k, v in shown.items()})
    name = "relational_memory" if options.shape == "uwcse" else f"relational_memory_{options.shape}"
    print(f"wrote {write_report(name, rows)}")


if __name__ == "__main__":
    main()
