"""Peak memory of generative learning on a relational dataset of UW-CSE's size.

    python benchmarks/bench_relational_memory.py            # writes results/relational_memory.json
    python benchmarks/bench_relational_memory.py --limit-gib 8

The dataset is :mod:`relational_data`'s (its :class:`~relational_data.Shape` defaults:
1,295 constants, 22 predicates, 41 clauses of up to three variables). ``mlncla learn -g``
runs in a child process whose peak resident memory, CPU and wall seconds come from
``os.wait4``; its address space is capped at ``--limit-gib`` (default 8) so that a run
that would need more fails with an out-of-memory error instead of taking the machine
down, and is reported as such. The target is 1 GiB.
"""

from __future__ import annotations

import argparse
import os
import resource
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


def _learn(model: Path, evidence: Path, out: Path, limit_bytes: int) -> dict[str, Any]:
    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))

    command = [sys.executable, "-m", "mlncla", "learn", str(model), "-t", str(evidence),
               "-g", "-o", str(out)]  # fmt: skip
    started = time.perf_counter()
    process = subprocess.Popen(
        command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, preexec_fn=cap
    )
    assert process.stderr is not None
    error = process.stderr.read().decode(errors="replace")
    _, status, usage = os.wait4(process.pid, 0)
    return {
        "command": " ".join(command),
        "exit_status": os.waitstatus_to_exitcode(status),
        "message": error.strip().splitlines()[-1] if error.strip() else "",
        "cpu_s": usage.ru_utime + usage.ru_stime,
        "wall_s": time.perf_counter() - started,
        "peak_mib": usage.ru_maxrss / 1024,
        "limit_gib": limit_bytes / 2**30,
        "target_mib": TARGET_MIB,
        "load_average": os.getloadavg()[0],
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--limit-gib", type=float, default=8.0, help="address-space cap")
    options = parser.parse_args()
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
    shape = Shape()
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        model_text, evidence_text = relational_dataset(shape)
        model, evidence = folder / "uwcse.mln", folder / "uwcse.db"
        model.write_text(model_text)
        evidence.write_text(evidence_text)
        row = {
            "case": "learn -g, UW-CSE-sized generated dataset",
            "shape": asdict(shape),
            "constants": shape.constants,
            "evidence_lines": evidence_text.count("\n"),
            **_learn(model, evidence, folder / "out.mln", int(options.limit_gib * 2**30)),
        }
    print({k: round(v, 3) if isinstance(v, float) else v for k, v in row.items()})
    print(f"wrote {write_report('relational_memory', [row])}")


if __name__ == "__main__":
    main()
