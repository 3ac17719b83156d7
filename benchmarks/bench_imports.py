"""What each command imports, and what its whole process costs (start-up included).

    python benchmarks/bench_imports.py            # writes results/imports.json
    python benchmarks/bench_imports.py --quick    # 3 runs per command instead of 7
    python benchmarks/bench_imports.py --repeat 15 --only "learn -g" --report imports-learn
                                  # more runs of the cases whose name holds the text
    python benchmarks/bench_imports.py --paired /path/to/old/src
                                  # each command's runs alternate with an older mlncla's
    python benchmarks/bench_imports.py --paired /path/to/old/src --instructions
                                  # and each command's instruction count (callgrind)
    PYTHONPATH=/path/to/old/src python benchmarks/bench_imports.py --baseline
                                  # an older mlncla alone: results/imports-baseline.json

Every child runs as an installed package does, with its bytecode cached
(``PYTHONDONTWRITEBYTECODE`` is dropped from its environment, and a first run of each
command, not counted, writes it). For each command: the number of modules of scipy,
scipy.optimize, lark, numba, llvmlite, tqdm and numpy.ma in
``sys.modules`` at exit (one run through a wrapper that prints them), and the median over
the runs of the whole process's CPU seconds (user + sys of the child, from
``resource.getrusage``) and wall seconds, and of ``python -c "import numpy"`` run in the
same rounds (the floor, under the same load). CPU is the fair figure on a machine shared
with other work; the report keeps the load average the runs saw. With ``--instructions``,
each command (and ``import numpy``) also runs once under valgrind's callgrind, whose
instruction count does not move with the load. Also: reading the smokers
evidence at 10,000 people (53,037 lines) in process, with the plain-line reader and with
the grammar alone, and ``learn -g`` with one BLAS thread (the default) and with BLAS's own
thread count.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).parent))
from common import run_process, write_report

from mlncla.datasets import dataset_path

# "python -m mlncla" rather than the console script, so that PYTHONPATH picks the source
MLNCLA = [sys.executable, "-m", "mlncla"]
NUMPY = [sys.executable, "-c", "import numpy"]
PACKAGES = ("scipy", "scipy.optimize", "lark", "numba", "llvmlite", "tqdm", "numpy.ma")
WRAPPER = """
import atexit, json, sys
def _report():
    counts = {p: sum(1 for m in list(sys.modules) if m == p or m.startswith(p + "."))
              for p in %r}
    with open(%r, "w") as handle:
        json.dump(counts, handle)
atexit.register(_report)
sys.argv = ["mlncla", *sys.argv[1:]]
from mlncla.cli import main
sys.exit(main())
"""
READ = """
import sys, time
sys.path.insert(0, {benchmarks!r})
from bench_grounding_scale import smokers_evidence
from mlncla.syntax.db_grammar import parse_with_grammar
from mlncla.syntax.db_parser import parse_database
from mlncla.syntax.source import SourceText
text = smokers_evidence(10_000)
for name, read in (("plain", lambda: parse_database(text)),
                   ("grammar", lambda: parse_with_grammar(SourceText(text)))):
    runs = []
    for _ in range({repeat} if name == "plain" else 3):
        started = time.process_time()
        database = read()
        runs.append(time.process_time() - started)
    print(name, len(database), min(runs), sorted(runs)[len(runs) // 2])
"""


def _imports(arguments: list[str], env: dict[str, str] | None) -> dict[str, int]:
    with tempfile.TemporaryDirectory() as folder:
        report = Path(folder) / "modules.json"
        code = WRAPPER % (PACKAGES, str(report))
        subprocess.run(
            [sys.executable, "-c", code, *arguments],
            check=True,
            capture_output=True,
            env={**os.environ, **(env or {})},
        )
        counts: dict[str, int] = json.loads(report.read_text())
        return counts


def _measure(
    case: str,
    arguments: list[str],
    repeat: int,
    env: dict[str, str] | None = None,
    paired: str | None = None,
    instructions: bool = False,
) -> dict[str, Any]:
    """The figures of one command; with ``paired`` (the ``src`` folder of another mlncla),
    its runs alternate with that version's, under the same load, as ``before_*``."""
    versions = {"after": env or {}}
    if paired is not None:
        versions["before"] = {**(env or {}), "PYTHONPATH": paired}
    runs: dict[str, list[dict[str, float]]] = {name: [] for name in versions}
    floor: list[float] = []  # `import numpy` alone, in the same rounds: the floor
    for version_env in versions.values():
        run_process([*MLNCLA, *arguments], version_env)  # warm: caches filled, bytecode written
    for index in range(repeat):
        for name in sorted(versions, reverse=index % 2 == 1):
            runs[name].append(run_process([*MLNCLA, *arguments], versions[name]))
        floor.append(run_process(NUMPY)["cpu_s"])
    row: dict[str, Any] = {
        "case": case,
        "command": "mlncla " + " ".join(arguments),
        "env": env or {},
        "load_average": os.getloadavg()[0],
    }
    row["import_numpy_cpu_s"] = statistics.median(floor)
    for name, version_env in versions.items():
        prefix = "" if name == "after" else "before_"
        row[prefix + "cpu_s"] = statistics.median(run["cpu_s"] for run in runs[name])
        row[prefix + "cpu_min_s"] = min(run["cpu_s"] for run in runs[name])
        row[prefix + "wall_s"] = statistics.median(run["wall_s"] for run in runs[name])
        row[prefix + "modules"] = _imports(arguments, version_env)
        if instructions:
            row[prefix + "instructions"] = _instructions([*MLNCLA, *arguments], version_env)
    if instructions:
        row["import_numpy_instructions"] = _instructions(NUMPY, {})
    return row


def _instructions(command: list[str], env: dict[str, str]) -> int | None:
    """Instructions the whole process executes (valgrind's callgrind), None without
    valgrind: unlike CPU seconds, the same for the same inputs whatever the load."""
    if shutil.which("valgrind") is None:
        return None
    with tempfile.TemporaryDirectory() as folder:
        done = subprocess.run(
            ["valgrind", "--tool=callgrind", f"--callgrind-out-file={folder}/out", *command],
            capture_output=True,
            text=True,
            env={**os.environ, **env},
        )
    found = re.search(r"Collected\s*:\s*(\d+)", done.stderr)
    return int(found.group(1)) if found else None


def _reading(repeat: int, baseline: bool) -> list[dict[str, Any]]:
    code = READ.format(benchmarks=str(Path(__file__).parent), repeat=repeat)
    if baseline:  # no plain-line reader: parse_database is the grammar
        code = code.replace("from mlncla.syntax.db_grammar", "# ").replace(
            '("grammar", lambda: parse_with_grammar(SourceText(text)))', ""
        )
    output = subprocess.run(
        [sys.executable, "-c", code], check=True, capture_output=True, text=True
    ).stdout
    rows = []
    for line in output.splitlines():
        name, literals, best, median = line.split()
        rows.append(
            {
                "case": f"read smokers N = 10,000 evidence ({literals} literals), "
                + ("parse_database (the grammar)" if baseline else name),
                "cpu_s": float(median),
                "cpu_min_s": float(best),
                "target_s": 0.5 if name == "plain" else None,
                "load_average": os.getloadavg()[0],
            }
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="3 runs per command, not 7")
    parser.add_argument(
        "--baseline", action="store_true", help="an mlncla without the plain-line reader"
    )
    parser.add_argument(
        "--paired",
        metavar="SRC",
        help="the src folder of another mlncla (e.g. the previous commit's), run in turn "
        "with this one for each command",
    )
    parser.add_argument("--repeat", type=int, help="runs per command (default 7)")
    parser.add_argument("--only", metavar="TEXT", help="only the cases whose name holds TEXT")
    parser.add_argument("--report", help="the report's name (default imports)")
    parser.add_argument(
        "--instructions",
        action="store_true",
        help="also count each command's instructions once under valgrind (callgrind)",
    )
    options = parser.parse_args()
    # Children run as an installed package does, with their bytecode cached.
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
    repeat = options.repeat or (3 if options.quick else 7)
    baseline, paired = options.baseline, options.paired

    def _command(case: str, arguments: list[str], *rest: Any) -> dict[str, Any] | None:
        if options.only is not None and options.only not in case:
            return None
        return _measure(case, arguments, *rest, instructions=options.instructions)

    data = dataset_path("zhu2014")
    rows: list[dict[str, Any] | None] = []
    with tempfile.TemporaryDirectory() as folder_name:
        folder = Path(folder_name)
        model, train, test = (str(data / n) for n in ("affordance.mln", "train.db", "test.db"))
        learned = str(folder / "learned.mln")
        learn = ["learn", model, "-t", train, "-q", "HasAffordance"]
        subprocess.run([*MLNCLA, *learn, "-o", learned], check=True, capture_output=True)
        infer = ["infer", learned, "-e", test, "-q", "HasAffordance", "-o", str(folder / "r")]
        rows.append(_command("infer, learned model, model cache warm", infer, repeat, None, paired))
        rows.append(
            _command(
                "infer, learned model, model cache off",
                infer,
                repeat,
                {"MLNCLA_MODEL_CACHE": "0"},
                paired,
            )
        )
        discriminative = [*learn, "-d", "-o", str(folder / "d.mln")]
        rows.append(_command("learn -d, 40 objects", discriminative, repeat, None, paired))
        generative = [*learn, "-g", "-o", str(folder / "g.mln")]
        rows.append(_command("learn -g, 40 objects (default)", generative, repeat, None, paired))
        if not baseline:
            rows.append(
                _command(
                    "learn -g, 40 objects (--blas-threads 0: BLAS's thread count)",
                    [*generative, "--blas-threads", "0"],
                    repeat,
                )
            )
        kb = str(folder / "kb.sqlite")
        subprocess.run(
            [*MLNCLA, "kb", "init", "--mln", model, "--query", "HasAffordance", kb],
            check=True, capture_output=True,
        )  # fmt: skip
        subprocess.run([*MLNCLA, "kb", "learn", "--db", train, kb], check=True, capture_output=True)
        query = ["kb", "query", kb, "-e", test, "-q", "HasAffordance", "-o", str(folder / "k")]
        # not paired: the knowledge base is written by this version, whose schema an older
        # version may not read
        rows.append(_command("kb query, after one learning step", query, repeat))
    if options.only is None or options.only in "read smokers":
        rows.extend(_reading(repeat, baseline))
    rows = [row for row in rows if row is not None]
    for row in rows:
        shown = {k: round(v, 3) if isinstance(v, float) else v for k, v in row.items()}
        shown.pop("command", None)
        print(shown)
    name = options.report or ("imports-baseline" if baseline else "imports")
    print(f"wrote {write_report(name, [row for row in rows if row is not None])}")


if __name__ == "__main__":
    started = time.perf_counter()
    main()
    print(f"{time.perf_counter() - started:.0f} s")
