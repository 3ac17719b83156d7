"""mlncla and Alchemy side by side: whole processes, CPU seconds and peak memory, paired.

    python benchmarks/bench_peers.py                         # mlncla only
    ALCHEMY_BIN=/opt/alchemy/bin python benchmarks/bench_peers.py   # and Alchemy 2.0
    python benchmarks/bench_peers.py --repeat 7 --people 100,1000

Each case is one command per system on the same files: inference on the learned affordance
model (22 test objects), discriminative and generative weight learning on the 40 training
objects, and MC-SAT on friends & smokers at each N (100 burn-in, 1,000 samples). The runs
of a case alternate between the systems (so both see the same load), ``--repeat`` times
(default 5), and the table gives the median CPU seconds (user + sys of the child, from
``os.wait4``), the median wall seconds, the largest peak resident memory (MiB) and the
ratio mlncla / Alchemy of the CPU medians. ``ALCHEMY_BIN`` is the folder holding Alchemy's
``infer`` and ``learnwts``; without it only mlncla runs. The report is
``results/peers.json``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).parent))
from bench_grounding_scale import SMOKERS, smokers_evidence
from common import write_report

from mlncla.datasets import dataset_path

MLNCLA = [sys.executable, "-m", "mlncla"]


def measure(command: list[str]) -> dict[str, float]:
    """CPU and wall seconds and peak resident MiB of one run of ``command``."""
    started = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    assert process.stderr is not None
    error = process.stderr.read()
    _, status, usage = os.wait4(process.pid, 0)
    process.returncode = os.waitstatus_to_exitcode(status)
    if process.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed: {error.decode(errors='replace')[-800:]}")
    return {
        "cpu_s": usage.ru_utime + usage.ru_stime,
        "wall_s": time.perf_counter() - started,
        "peak_mib": usage.ru_maxrss / 1024,  # kilobytes on Linux
    }


def _cases(folder: Path, alchemy: Path | None, people: list[int]) -> list[dict[str, Any]]:
    """Each case: its name and, per system, the command (Alchemy's None without it)."""
    data = dataset_path("zhu2014")
    model, train, test = (str(data / n) for n in ("affordance.mln", "train.db", "test.db"))
    learned = folder / "learned.mln"
    subprocess.run(
        [*MLNCLA, "learn", model, "-t", train, "-q", "HasAffordance", "-o", str(learned)],
        check=True, capture_output=True,
    )  # fmt: skip

    def alchemy_command(tool: str, *arguments: str) -> list[str] | None:
        return None if alchemy is None else [str(alchemy / tool), *arguments]

    out = str(folder / "out")
    cases = [
        {
            "case": "infer, learned affordance model, 22 objects",
            "mlncla": [*MLNCLA, "infer", str(learned), "-e", test, "-q", "HasAffordance",
                       "-o", out],
            "alchemy": alchemy_command("infer", "-i", str(learned), "-e", test, "-r", out,
                                       "-q", "HasAffordance"),
        },
        {
            "case": "learn -d, 40 objects",
            "mlncla": [*MLNCLA, "learn", model, "-t", train, "-q", "HasAffordance", "-d",
                       "-o", out],
            "alchemy": alchemy_command("learnwts", "-d", "-i", model, "-o", out, "-t", train,
                                       "-ne", "HasAffordance"),
        },
        {
            "case": "learn -g, 40 objects",
            "mlncla": [*MLNCLA, "learn", model, "-t", train, "-q", "HasAffordance", "-g",
                       "-o", out],
            "alchemy": alchemy_command("learnwts", "-g", "-i", model, "-o", out, "-t", train),
        },
    ]  # fmt: skip
    smokers = folder / "smokers.mln"
    smokers.write_text(SMOKERS)
    for n in people:
        evidence = folder / f"smokers-{n}.db"
        evidence.write_text(smokers_evidence(n))
        cases.append(
            {
                "case": f"MC-SAT, friends & smokers, N = {n:,}",
                "mlncla": [*MLNCLA, "infer", str(smokers), "-e", str(evidence), "-q",
                           "Smokes,Cancer", "--method", "mcsat", "--burn-in", "100",
                           "--samples", "1000", "-o", out],
                "alchemy": alchemy_command("infer", "-ms", "-i", str(smokers), "-e",
                                           str(evidence), "-r", out, "-q", "Smokes,Cancer",
                                           "-mcmcBurnInSteps", "100", "-maxSteps", "1100"),
            }
        )  # fmt: skip
    return cases


def _row(case: dict[str, Any], repeat: int) -> dict[str, Any]:
    systems = [s for s in ("mlncla", "alchemy") if case[s] is not None]
    for system in systems:
        measure(case[system])  # warm: files read, caches filled, kernels compiled
    runs: dict[str, list[dict[str, float]]] = {s: [] for s in systems}
    for index in range(repeat):
        for system in systems if index % 2 == 0 else systems[::-1]:
            runs[system].append(measure(case[system]))
    row: dict[str, Any] = {"case": case["case"], "load_average": os.getloadavg()[0]}
    for system in systems:
        row[system] = {
            "command": " ".join(case[system]),
            "cpu_s": statistics.median(r["cpu_s"] for r in runs[system]),
            "cpu_min_s": min(r["cpu_s"] for r in runs[system]),
            "wall_s": statistics.median(r["wall_s"] for r in runs[system]),
            "peak_mib": max(r["peak_mib"] for r in runs[system]),
        }
    if "alchemy" in row:
        row["cpu_ratio"] = row["mlncla"]["cpu_s"] / max(row["alchemy"]["cpu_s"], 1e-9)
    return row


def _table(rows: list[dict[str, Any]]) -> str:
    lines = [
        f"{'case':<46} {'mlncla CPU s':>12} {'wall s':>7} {'MiB':>6}"
        f" {'Alchemy CPU s':>13} {'wall s':>7} {'MiB':>6} {'ratio':>6}"
    ]
    for row in rows:
        m = row["mlncla"]
        line = f"{row['case']:<46} {m['cpu_s']:>12.3f} {m['wall_s']:>7.3f} {m['peak_mib']:>6.0f}"
        if "alchemy" in row:
            a = row["alchemy"]
            line += (
                f" {a['cpu_s']:>13.3f} {a['wall_s']:>7.3f} {a['peak_mib']:>6.0f}"
                f" {row['cpu_ratio']:>6.2f}"
            )
        lines.append(line)
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=5, help="runs per system and case")
    parser.add_argument(
        "--people", default="100,1000,3000", help="friends & smokers sizes, comma-separated"
    )
    options = parser.parse_args()
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)  # as an install runs: bytecode cached
    alchemy = Path(os.environ["ALCHEMY_BIN"]) if os.environ.get("ALCHEMY_BIN") else None
    people = [int(n) for n in options.people.split(",") if n]
    with tempfile.TemporaryDirectory() as name:
        rows = [_row(case, options.repeat) for case in _cases(Path(name), alchemy, people)]
    print(_table(rows))
    print(f"wrote {write_report('peers', rows)}")


if __name__ == "__main__":
    main()
