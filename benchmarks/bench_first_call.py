"""The first sampled query after an install: what it costs, and what the cache build costs.

    python benchmarks/bench_first_call.py [--baseline REVISION]   # results/first_call.json

Each revision (this checkout's ``src/mlncla`` and the ``--baseline`` git revision's,
by default where this branch left ``main``) is copied to a fresh folder without any
``__pycache__`` and run with an empty ``NUMBA_CACHE_DIR`` and an empty user cache, as
after an install:

* per case, ``first``: the whole ``mlncla infer`` process (``python -m mlncla``) on the
  empty cache: CPU and wall seconds (resource usage of the finished child; the background
  build it starts is not its child, so not in it) and ``build``: that build's CPU and wall
  seconds, from its status file once it is over; then ``warm``: the same command in new
  processes, the cache filled, the two revisions in turn (``--rounds`` pairs);
* in process, the cache empty: the first and the second MC-SAT call (golden case, 10
  samples, 1 burn-in: the figure quoted before, 23.6 s), and the build the first started;
* in process, the cache filled: the first call (loading the kernels) and the median of 3
  further calls of ``infer`` for MC-SAT and Gibbs on friends & smokers with 100 people,
  the revisions in turn (``--rounds`` pairs): the warm path.

Cases: the friends & smokers golden case (4 people) with MC-SAT and Gibbs, and friends &
smokers with 100 people with MC-SAT, all with the defaults (4 chains, 100 burn-in each,
1,000 samples in all).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from collections.abc import Callable
from functools import partial
from io import BytesIO
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).parent))
from bench_grounding_scale import SMOKERS, smokers_evidence
from common import run_process, write_report

ROOT = Path(__file__).parents[1]
GOLDEN = ROOT / "tests" / "golden" / "conformance" / "smokers"
WARM_CALLS = """
import json, sys, time
from mlncla.syntax import load_mln, load_evidence
from mlncla.inference import infer
m = load_mln(sys.argv[1])
e = load_evidence(m, [sys.argv[2]], query=["Smokes", "Cancer"])
out = {}
for method in ("mcsat", "gibbs"):
    times = []
    for _ in range(4):
        t = time.process_time()
        infer(m, e, query=["Smokes", "Cancer"], method=method, seed=1, exact_max_atoms=0)
        times.append(time.process_time() - t)
    out[method] = times
print(json.dumps(out))
"""


FIRST_CALL = """
import json, sys, time
from mlncla.syntax import load_mln, load_evidence
from mlncla.inference import infer
m = load_mln(sys.argv[1])
e = load_evidence(m, [sys.argv[2]], query=["Smokes", "Cancer"])
times = []
for _ in range(2):
    t = time.process_time()
    infer(m, e, query=["Smokes", "Cancer"], method="mcsat", samples=10, burn_in=1,
          exact_max_atoms=0)
    times.append(time.process_time() - t)
print(json.dumps(times))
"""


def _package(revision: str | None, folder: Path) -> Path:
    """A fresh copy of ``src/mlncla`` (of the git ``revision``, or of this checkout)."""
    target = folder / "site"
    target.mkdir(parents=True)
    if revision is None:
        shutil.copytree(
            ROOT / "src" / "mlncla",
            target / "mlncla",
            ignore=shutil.ignore_patterns("__pycache__"),
        )
    else:
        archive = subprocess.run(
            ["git", "-C", str(ROOT), "archive", revision, "src/mlncla"],
            check=True,
            capture_output=True,
        ).stdout
        with tarfile.open(fileobj=BytesIO(archive)) as tar:
            tar.extractall(folder / "tree", filter="data")
        shutil.move(folder / "tree" / "src" / "mlncla", target / "mlncla")
    return target


def _environment(site: Path, numba: Path, user: Path) -> dict[str, str]:
    return {
        "PYTHONPATH": str(site),
        "NUMBA_CACHE_DIR": str(numba),
        "XDG_CACHE_HOME": str(user),
        "MLNCLA_KERNELS": "auto",
    }


def _build_status(numba: Path, timeout: float = 1200.0) -> dict[str, Any] | None:
    """The background build's status once it is over (None if none started within 10 s)."""
    started = time.monotonic()
    while time.monotonic() - started < timeout:
        found = list(numba.rglob("mlncla-kernels.json"))
        if found:
            status: dict[str, Any] = json.loads(found[0].read_text())
            if "finished" in status:
                return status
            if "error" in status:
                raise RuntimeError(f"the kernel build failed: {status['error']}")
        elif time.monotonic() - started > 10:
            return None
        time.sleep(0.5)
    raise TimeoutError("the kernel build did not finish")


def _case_commands(folder: Path) -> list[tuple[str, list[str]]]:
    smokers = folder / "smokers-100.mln"
    smokers.write_text(SMOKERS)
    evidence = folder / "smokers-100.db"
    evidence.write_text(smokers_evidence(100))
    infer = [sys.executable, "-m", "mlncla", "infer"]
    out = ["-q", "Smokes,Cancer", "-o", str(folder / "out.result")]
    golden = [str(GOLDEN / "model.mln"), "-e", str(GOLDEN / "evidence.db")]
    return [
        ("golden friends & smokers (4 people), MC-SAT",
         [*infer, *golden, *out, "--method", "mcsat"]),
        ("golden friends & smokers (4 people), Gibbs",
         [*infer, *golden, *out, "--method", "gibbs"]),
        ("friends & smokers, 100 people, MC-SAT",
         [*infer, str(smokers), "-e", str(evidence), *out, "--method", "mcsat"]),
    ]  # fmt: skip


def _fresh(revision: str | None, folder: Path) -> dict[str, str]:
    """A fresh copy of ``revision`` with empty caches: its environment."""
    work = Path(tempfile.mkdtemp(dir=folder))
    site = _package(revision, work)
    (work / "numba").mkdir()
    return _environment(site, work / "numba", work / "user")


def _first(command: list[str], env: dict[str, str], label: str) -> dict[str, Any]:
    """The command on an empty cache, and the build it started (once it is over)."""
    first = run_process(command, env)
    build = _build_status(Path(env["NUMBA_CACHE_DIR"]))
    row: dict[str, Any] = {
        "revision": label,
        "first_cpu_s": first["cpu_s"],
        "first_wall_s": first["wall_s"],
    }
    if build is not None:
        row.update(build_cpu_s=build["cpu_s"], build_wall_s=build["wall_s"])
    return row


def _warm_calls(env: dict[str, str], folder: Path) -> dict[str, float]:
    """In one process, the cache filled: the first and the median further calls."""
    arguments = [str(folder / "smokers-100.mln"), str(folder / "smokers-100.db")]
    output = subprocess.run([sys.executable, "-c", WARM_CALLS, *arguments],
                            env={**os.environ, **env}, check=True, capture_output=True,
                            text=True).stdout  # fmt: skip
    times = json.loads(output.splitlines()[-1])
    return {
        **{f"{m}_first_s": t[0] for m, t in times.items()},
        **{f"{m}_warm_s": statistics.median(t[1:]) for m, t in times.items()},
    }


def _paired(
    rounds: int, labels: list[str], run: Callable[[str], dict[str, float]]
) -> dict[str, dict[str, list[float]]]:
    """``run(label)`` -> {figure: value}, the labels interleaved over ``rounds``."""
    figures: dict[str, dict[str, list[float]]] = {label: {} for label in labels}
    for _ in range(rounds):
        for label in labels:
            for key, value in run(label).items():
                figures[label].setdefault(key, []).append(value)
    return figures


def _first_call_in_process(revision: str | None, folder: Path, label: str) -> dict[str, Any]:
    """The first and second MC-SAT call (golden case, 10 samples) in one process, the
    cache empty: the in-process figure the issue quotes (23.6 s before)."""
    env = _fresh(revision, folder)
    arguments = [str(GOLDEN / "model.mln"), str(GOLDEN / "evidence.db")]
    output = subprocess.run([sys.executable, "-c", FIRST_CALL, *arguments],
                            env={**os.environ, **env}, check=True, capture_output=True,
                            text=True).stdout  # fmt: skip
    first, second = json.loads(output.splitlines()[-1])
    build = _build_status(Path(env["NUMBA_CACHE_DIR"]))
    row = {"revision": label, "first_call_cpu_s": first, "second_call_cpu_s": second}
    if build is not None:
        row.update(build_cpu_s=build["cpu_s"], build_wall_s=build["wall_s"])
    return row


def _warm_command(
    command: list[str], environments: dict[str, dict[str, str]], label: str
) -> dict[str, float]:
    return {"warm_cpu_s": run_process(command, environments[label])["cpu_s"]}


def _in_process(filled: dict[str, dict[str, str]], folder: Path, label: str) -> dict[str, float]:
    return _warm_calls(filled[label], folder)


def _medians(case: str, figures: dict[str, dict[str, list[float]]]) -> list[dict[str, Any]]:
    return [
        {
            "case": case,
            "revision": label,
            "runs": len(next(iter(values.values()))),
            **{f"{key}_median": statistics.median(v) for key, v in values.items()},
            **{f"{key}_min": min(v) for key, v in values.items()},
        }
        for label, values in figures.items()
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--baseline", help="git revision to pair with (default: where this branch left main)"
    )
    parser.add_argument("--rounds", type=int, default=7, help="paired rounds of the warm runs")
    parser.add_argument("--report", default="first_call", help="name of the JSON report")
    parser.add_argument(
        "--only", choices=["commands", "in-process", "warm"], action="append",
        help="run only these parts (default: all)",
    )  # fmt: skip
    arguments = parser.parse_args()
    if arguments.baseline is None:
        arguments.baseline = subprocess.run(
            ["git", "-C", str(ROOT), "merge-base", "HEAD", "main"],
            check=True, capture_output=True, text=True,
        ).stdout.strip()[:12]  # fmt: skip
    revisions = [(None, "this checkout"), (arguments.baseline, arguments.baseline)]
    labels = [label for _, label in revisions]
    parts = set(arguments.only or ["commands", "in-process", "warm"])
    rows: list[dict[str, Any]] = []

    def keep(row: dict[str, Any]) -> None:
        print(json.dumps(row))
        rows.append(row)

    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        cases = _case_commands(folder)
        for case, command in cases if "commands" in parts else []:
            environments: dict[str, dict[str, str]] = {}
            for revision, label in revisions:
                environments[label] = _fresh(revision, folder)
                keep({"case": case, **_first(command, environments[label], label)})

            warm = partial(_warm_command, command, environments)
            for row in _medians(case + ", warm cache", _paired(arguments.rounds, labels, warm)):
                keep(row)
        for revision, label in revisions if "in-process" in parts else []:
            keep({"case": "in process, empty cache, golden friends & smokers, MC-SAT, "
                  "10 samples", **_first_call_in_process(revision, folder, label)})  # fmt: skip
        if "warm" in parts:
            filled: dict[str, dict[str, str]] = {}
            for revision, label in revisions:
                filled[label] = {**_fresh(revision, folder), "MLNCLA_KERNELS": "compile"}
                _warm_calls(filled[label], folder)  # fills the cache
            figures = _paired(arguments.rounds, labels, partial(_in_process, filled, folder))
            for row in _medians("in process, warm cache, friends & smokers, 100 people", figures):
                keep(row)
    print(f"wrote {write_report(arguments.report, rows)}")


if __name__ == "__main__":
    main()
