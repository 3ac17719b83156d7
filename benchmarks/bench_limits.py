"""How fast, and in how little memory, a model beyond the grounding limits is refused.

    python benchmarks/bench_limits.py          # writes results/limits.json

* ``mlncla infer`` of a 4-ary predicate over 1,000 constants (10^12 ground atoms, a
  931 GiB atom table): refused by ``--max-ground-atoms`` before anything is allocated;
* ``mlncla infer`` of a formula with four variables over 1,000 constants over unary
  predicates (2,000 atoms, 5 x 10^12 candidate literals): refused by
  ``--max-ground-literals`` from the join planner's estimate;
* both again in one process with the modules loaded (the refusal alone), and
  ``mlncla --version`` as the floor of a whole process.

Whole-process figures are the median of 5 runs: wall and CPU seconds and the peak
resident memory of the process. The issue asks for a refusal within 1 s.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).parent))
from common import write_report

MLNCLA = str(Path(sys.executable).parent / "mlncla")
CONSTANTS = "t = {" + ", ".join(f"C{i}" for i in range(1000)) + "}\n"
MODELS = {
    "atom table: R(t,t,t,t) over 1,000 constants (10^12 atoms)": (
        CONSTANTS + "R(t, t, t, t)\nS(t)\n1 R(a, b, c, d) => S(a)\n",
        "S",
        "--max-ground-atoms",
    ),
    "ground network: S(a) ^ S(b) ^ S(c) ^ S(d) => T(a) over 1,000 constants": (
        CONSTANTS + "S(t)\nT(t)\n1 S(a) ^ S(b) ^ S(c) ^ S(d) => T(a)\n",
        "T",
        "--max-ground-literals",
    ),
}


def _run(command: list[str]) -> dict[str, float]:
    """Wall and CPU seconds, peak resident MiB and exit status of one process."""
    started = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(process.pid, 0)
    wall = time.perf_counter() - started
    assert process.stderr is not None
    process.stderr.close()
    return {
        "wall_s": wall,
        "cpu_s": usage.ru_utime + usage.ru_stime,
        "peak_rss_mib": usage.ru_maxrss / 1024,
        "exit_status": float(os.waitstatus_to_exitcode(status)),
    }


def _median(command: list[str], repeat: int = 5) -> dict[str, float]:
    runs = [_run(command) for _ in range(repeat)]
    return {key: statistics.median(run[key] for run in runs) for key in runs[0]}


def _in_process(model: Path, query: str) -> tuple[float, str]:
    import contextlib
    import io

    import mlncla.cli.infer  # noqa: F401  (loaded before the clock starts)
    from mlncla.cli import main

    err = io.StringIO()
    started = time.perf_counter()
    with contextlib.redirect_stderr(err):
        status = main(["infer", str(model), "-q", query])
    elapsed = time.perf_counter() - started
    assert status == 1, err.getvalue()
    return elapsed, err.getvalue().splitlines()[0]


def main() -> None:
    rows: list[dict[str, Any]] = [{"case": "mlncla --version", **_median([MLNCLA, "--version"])}]
    with tempfile.TemporaryDirectory() as folder:
        for case, (text, query, option) in MODELS.items():
            model = Path(folder) / f"{option.strip('-')}.mln"
            model.write_text(text)
            # the first run parses the model and fills the model cache, as a user's first
            # call does; the medians are of the runs after it
            first = _run([MLNCLA, "infer", str(model), "-q", query])
            whole = _median([MLNCLA, "infer", str(model), "-q", query])
            refusal_s, message = _in_process(model, query)
            rows.append(
                {
                    "case": case,
                    "limit": option,
                    "first_process": first,
                    **whole,
                    "refusal_in_process_s": refusal_s,
                    "message": message,
                    "target_s": 1.0,
                }
            )
    rows.append({"case": "load average at the end", "load_1min": os.getloadavg()[0]})
    for row in rows:
        print({k: round(v, 3) if isinstance(v, float) else v for k, v in row.items()})
    print(f"wrote {write_report('limits', rows)}")


if __name__ == "__main__":
    main()
