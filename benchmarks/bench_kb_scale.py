"""A cumulative step after 40 and after 20,000 objects seen, in memory and stored.

    python benchmarks/bench_kb_scale.py        # writes benchmarks/results/kb_scale.json

Two knowledge bases (and two in-memory learners) are brought to 40 and to 20,000 objects
seen: the bundled training objects, or synthetic objects resampled from them
(``ObjectDataset.synthetic``) in one step. Then both take the same steps of 5 new
synthetic objects, alternating between the two so that a busy machine slows both alike.
Reported: median and maximum step time, and the bytes each step adds to the file.

Then the cost of opening each file (``KnowledgeBase.open``: SQLite's quick check, the meta
checksum, the last step's checksum and decompression), split into its parts and next to an
open without checks and a full ``verify_file``; also for a knowledge base of ``MANY`` steps
of 5 objects each, whose file is above ``StoreOptions.quick_check_bytes``: opened with the
bounded check, and with a full quick check for comparison. The files were just written,
so they are in the page cache (a cold read of the file from disk adds the time to read it
once).
"""

from __future__ import annotations

import sqlite3
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).parent))
from common import write_report

from mlncla.datasets import load_zhu2014
from mlncla.knowledge import CumulativeLearner, LearnerConfig
from mlncla.model import Database
from mlncla.model.evidence import GroundLiteral
from mlncla.store import KnowledgeBase, verify_file
from mlncla.store.connections import Connections, StoreHooks, StoreOptions
from mlncla.store.schema import check_file, quick_check

STEPS = 40
SEEN = (40, 20_000)
MANY = 1_000
REPEAT = 7
FULL_QUICK_CHECK = StoreOptions(quick_check_bytes=1 << 60)


def _median(function: Any) -> float:
    times = []
    for _ in range(REPEAT):
        started = time.perf_counter()
        function()
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def _open_costs(path: Path) -> dict[str, Any]:
    """Seconds to open ``path`` with its checks, and what each part costs."""

    def unchecked() -> None:  # what opening did before the checks: the schema version
        connection = sqlite3.connect(path)
        connection.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
        connection.close()

    def quick() -> None:
        connection = sqlite3.connect(path)
        quick_check(connection, path)
        connection.close()

    def checks() -> None:
        connections = Connections(path, StoreOptions(), StoreHooks())
        check_file(connections)
        connections.close()

    started = time.perf_counter()
    result = verify_file(path)
    verify = time.perf_counter() - started
    assert result.sound, result.problems
    with KnowledgeBase.open(path) as kb:
        steps = kb.step + 1
    return {
        "steps": steps,
        "file_bytes": path.stat().st_size,
        "open_s": _median(lambda: KnowledgeBase.open(path).close()),
        "open_full_quick_check_s": _median(
            lambda: KnowledgeBase.open(path, options=FULL_QUICK_CHECK).close()
        ),
        "open_unchecked_s": _median(unchecked),
        "quick_check_s": _median(quick),
        "checks_s": _median(checks),
        "read_last_knowledge_s": _median(lambda: _last_knowledge(path)),
        "verify_s": verify,
    }


def _last_knowledge(path: Path) -> None:
    with KnowledgeBase.open(path) as kb:
        kb.knowledge()


def _print_open(label: str, row: dict[str, Any]) -> None:
    print(
        f"{label}: open {row['open_s'] * 1000:.1f} ms "
        f"(full quick check {row['open_full_quick_check_s'] * 1000:.1f} ms) "
        f"(unchecked {row['open_unchecked_s'] * 1000:.2f} ms; "
        f"quick check {row['quick_check_s'] * 1000:.1f} ms) for {row['steps']:,} steps, "
        f"{row['file_bytes'] / 1e6:.1f} MB; open + read the last knowledge "
        f"{row['read_last_knowledge_s'] * 1000:.0f} ms; verify {row['verify_s']:.1f} s"
    )


def _renamed(database: Database, prefix: str) -> Database:
    """The same objects under new names, so that every step brings new objects."""
    return Database(
        tuple(
            GroundLiteral(lit.predicate, (f"{prefix}{lit.args[0]}", *lit.args[1:]), lit.truth)
            for lit in database.literals
        )
    )


def main() -> None:
    data = load_zhu2014()
    config = LearnerConfig(query=(data.query,))
    first = {
        40: data.training(data.train_objects),
        20_000: _renamed(data.synthetic(20_000, seed=3), "S"),
    }
    steps = [_renamed(data.synthetic(5, seed=100 + k), f"N{k}_") for k in range(STEPS + 1)]
    with tempfile.TemporaryDirectory() as folder:
        learners, kbs = {}, {}
        for seen in SEEN:
            print(f"bringing a learner and a knowledge base to {seen:,} objects seen ...")
            learners[seen] = CumulativeLearner.from_mln(data.mln, config)
            learners[seen].learn(evidence=first[seen])
            kbs[seen] = KnowledgeBase.create(Path(folder) / f"kb{seen}.sqlite", data.mln, config)
            kbs[seen].learn(evidence=[first[seen]])
        memory: dict[int, list[float]] = {s: [] for s in SEEN}
        stored: dict[int, list[float]] = {s: [] for s in SEEN}
        grown: dict[int, list[int]] = {s: [] for s in SEEN}
        for k, step in enumerate(steps):
            for seen in SEEN:
                started = time.perf_counter()
                learners[seen].learn(evidence=step)
                memory[seen].append(time.perf_counter() - started)
                path = kbs[seen].path
                size = path.stat().st_size + Path(f"{path}-wal").stat().st_size
                started = time.perf_counter()
                kbs[seen].learn(evidence=[step])
                stored[seen].append(time.perf_counter() - started)
                grown[seen].append(path.stat().st_size + Path(f"{path}-wal").stat().st_size - size)
            if k == 0:  # warm-up
                for seen in SEEN:
                    memory[seen].clear()
                    stored[seen].clear()
                    grown[seen].clear()
        for kb in kbs.values():
            kb.close()
        opens = {seen: _open_costs(kbs[seen].path) for seen in SEEN}
        print(f"bringing a knowledge base to {MANY:,} steps ...")
        many = KnowledgeBase.create(Path(folder) / "many.sqlite", data.mln, config)
        for k in range(MANY - 1):
            many.learn(evidence=[_renamed(data.synthetic(5, seed=10_000 + k), f"M{k}_")])
        many.close()
        opens[MANY] = _open_costs(many.path)
    rows = []
    for seen in SEEN:
        row = {
            "objects_seen": seen,
            "steps": STEPS,
            "step_in_memory": {
                "median_s": statistics.median(memory[seen]),
                "max_s": max(memory[seen]),
            },
            "step_stored": {
                "median_s": statistics.median(stored[seen]),
                "max_s": max(stored[seen]),
            },
            "bytes_per_step": statistics.mean(grown[seen]),
        }
        row["open"] = opens[seen]
        rows.append(row)
        _print_open(f"{seen:>6,} objects seen", opens[seen])
        print(
            f"{seen:>6,} objects seen: step {row['step_in_memory']['median_s'] * 1000:6.1f} ms "
            f"in memory, {row['step_stored']['median_s'] * 1000:6.1f} ms stored "
            f"(max {row['step_stored']['max_s'] * 1000:.1f} ms), "
            f"{row['bytes_per_step'] / 1000:.1f} KB per step"
        )
    small, large = rows
    for kind in ("step_in_memory", "step_stored"):
        ratio = large[kind]["median_s"] / small[kind]["median_s"]
        print(f"{kind}: 20,000 / 40 = {ratio:.2f} (target <= 1.2)")
        large[f"{kind}_ratio_to_40"] = ratio
    rows.append({"objects_seen": 40 + 5 * (MANY - 1), "steps": MANY, "open": opens[MANY]})
    _print_open(f"{MANY:,} steps", opens[MANY])
    print(f"wrote {write_report('kb_scale', rows)}")


if __name__ == "__main__":
    main()
