"""Exact inference by variable elimination (issue: exact where the structure allows).

    python benchmarks/bench_exact.py          # writes benchmarks/results/exact.json
    python benchmarks/bench_exact.py --quick  # fewer grids and networks
    python benchmarks/bench_exact.py --large  # also a 5,000-atom chain, a 2,000-atom tree,
                                              # 2 x 1000 steps of Yale shooting

Families, each with soft and hard clauses: chains, random trees, grids of growing width
(length 20), a Yale-shooting model in the event calculus (load / shoot / wait per person
and time step, the fluents Alive and Loaded unknown), and a Bayesian network written as
an MLN (burglary / earthquake / alarm / calls; households of a region share one
earthquake). For every instance: treewidth and
largest table found, the time of inference by elimination (``method="exact"``,
``exact_max_atoms=0``: every component eliminated; warm, median of 3), of grounding alone,
and of the solver per component (the difference, divided); and its error against

* enumeration (``exact_max_table=0`` on components of at most 20 atoms) on small ones,
* the Bayesian network's own exact posterior (per household, summed by brute force) for
  the network,
* and, on large ones, what ``auto`` did before elimination (``exact_max_table=0``:
  Gibbs / MC-SAT, 1000 samples x 4 chains) measured against elimination.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import timed, write_report

from mlncla.grounding import GroundingOptions, ground
from mlncla.inference import infer
from mlncla.model import Evidence
from mlncla.model.mln import MLN
from mlncla.syntax import parse_database, parse_mln

CHAIN = """Next(node, node)
Obs(node)
Stop(node)
P(node)
0.8 Next(x, y) => (P(x) <=> P(y))
1.5 Obs(x) => P(x)
-0.3 P(x)
Next(x, y) ^ Stop(x) => !P(y).
"""

TREE = """Parent(node, node)
Obs(node)
Lock(node)
P(node)
1.2 Parent(x, y) => (P(x) <=> P(y))
-0.7 Parent(x, y) ^ P(x) ^ P(y)
1.0 Obs(x) => P(x)
Parent(x, y) ^ Lock(y) => (P(x) <=> P(y)).
"""

GRID = """Right(cell, cell)
Down(cell, cell)
Obs(cell)
Forbid(cell)
P(cell)
0.6 Right(a, b) => (P(a) <=> P(b))
-0.5 Down(a, b) => (P(a) <=> P(b))
1.1 Obs(a) => P(a)
-0.4 P(a)
Forbid(a) => !P(a).
"""

# A Yale-shooting model in the discrete event calculus (Hanks & McDermott 1987; Mueller,
# *Commonsense Reasoning*, ch. 2): per person, actions at each time step as evidence, the
# fluents Alive and Loaded unknown after the start; effect axioms soft (a gun may
# misfire), inertia soft, "the dead stay dead" hard.
EVENT_CALCULUS = """Next(time, time)
Load(person, time)
Shoot(person, time)
Alive(person, time)
Loaded(person, time)
3 Load(p, t) ^ Next(t, s) => Loaded(p, s)
2.5 Shoot(p, t) ^ Loaded(p, t) ^ Next(t, s) => !Alive(p, s)
2 Shoot(p, t) ^ Next(t, s) => !Loaded(p, s)
2 Alive(p, t) ^ !Shoot(p, t) ^ Next(t, s) => Alive(p, s)
1.5 Loaded(p, t) ^ !Shoot(p, t) ^ Next(t, s) => Loaded(p, s)
1.5 !Loaded(p, t) ^ !Load(p, t) ^ Next(t, s) => !Loaded(p, s)
!Alive(p, t) ^ Next(t, s) => !Alive(p, s).
"""

# P(B) = .01, P(E) = .02, P(A | B, E), P(J | A), P(M | A) (Pearl's alarm network)
P_B, P_E = 0.01, 0.02
P_A = {(1, 1): 0.95, (1, 0): 0.94, (0, 1): 0.29, (0, 0): 0.001}
P_J = {1: 0.90, 0: 0.05}
P_M = {1: 0.70, 0: 0.01}


def _log(p: float) -> str:
    return f"{math.log(p):.12f}"


def alarm_model() -> str:
    """Each CPT entry as a formula weighted log p (the MLN's distribution is the BN's)."""
    lines = [
        "In(house, region)",
        "Burglary(house)",
        "Earthquake(region)",
        "Alarm(house)",
        "JohnCalls(house)",
        "MaryCalls(house)",
        f"{_log(P_B)} Burglary(h)",
        f"{_log(1 - P_B)} !Burglary(h)",
        f"{_log(P_E)} Earthquake(r)",
        f"{_log(1 - P_E)} !Earthquake(r)",
    ]
    for (b, e), p in P_A.items():
        given = f"In(h, r) ^ {'' if b else '!'}Burglary(h) ^ {'' if e else '!'}Earthquake(r)"
        lines.append(f"{_log(p)} {given} ^ Alarm(h)")
        lines.append(f"{_log(1 - p)} {given} ^ !Alarm(h)")
    for name, table in (("JohnCalls", P_J), ("MaryCalls", P_M)):
        for a, p in table.items():
            alarm = f"{'' if a else '!'}Alarm(h)"
            lines.append(f"{_log(p)} {alarm} ^ {name}(h)")
            lines.append(f"{_log(1 - p)} {alarm} ^ !{name}(h)")
    return "\n".join(lines) + "\n"


def alarm_reference(calls: list[tuple[int | None, int | None]]) -> dict[str, float]:
    """Exact posteriors of one region's network by brute force: for each value of the
    earthquake, the houses are independent; each sums over its burglary and alarm."""
    posterior: dict[str, float] = {}
    by_quake = []
    for e in (0, 1):
        weight = P_E if e else 1 - P_E
        houses = []
        for john, mary in calls:
            table: dict[tuple[int, int, int, int], float] = {}
            for b, a, j, m in itertools.product((0, 1), repeat=4):
                if (john is not None and j != john) or (mary is not None and m != mary):
                    continue
                p = (P_B if b else 1 - P_B) * (P_A[(b, e)] if a else 1 - P_A[(b, e)])
                p *= (P_J[a] if j else 1 - P_J[a]) * (P_M[a] if m else 1 - P_M[a])
                table[(b, a, j, m)] = p
            total = sum(table.values())
            weight *= total
            houses.append({k: v / total for k, v in table.items()})
        by_quake.append((weight, houses))
    z = sum(w for w, _ in by_quake)
    posterior["Earthquake(R)"] = by_quake[1][0] / z
    for i, (john, mary) in enumerate(calls):
        for position, name in ((0, "Burglary"), (1, "Alarm"), (2, "JohnCalls"), (3, "MaryCalls")):
            if (name == "JohnCalls" and john is not None) or (
                name == "MaryCalls" and mary is not None
            ):
                continue
            posterior[f"{name}(H{i})"] = sum(
                w / z * sum(p for k, p in houses[i].items() if k[position])
                for w, houses in by_quake
            )
    return posterior


def _evidence(text: str, db: str, query: list[str], closed: list[str]) -> tuple[MLN, Evidence]:
    mln = parse_mln(text)
    evidence = Evidence.from_databases(
        mln.signature, [parse_database(db)], query=query, closed_world=closed
    )
    return mln, evidence


def chain(n: int, rng: np.random.Generator) -> tuple[str, str]:
    lines = [f"Next(N{i}, N{i + 1})" for i in range(n - 1)]
    lines += [f"Obs(N{i})" for i in np.flatnonzero(rng.random(n) < 0.2)]
    lines += [f"Stop(N{i})" for i in np.flatnonzero(rng.random(n) < 0.05)]
    return CHAIN, "\n".join(lines) + "\n"


def tree(n: int, rng: np.random.Generator) -> tuple[str, str]:
    lines = [f"Parent(N{int(rng.integers(i))}, N{i})" for i in range(1, n)]
    lines += [f"Obs(N{i})" for i in np.flatnonzero(rng.random(n) < 0.2)]
    lines += [f"Lock(N{i})" for i in np.flatnonzero(rng.random(n) < 0.1)]
    return TREE, "\n".join(lines) + "\n"


def grid(rows: int, width: int, rng: np.random.Generator) -> tuple[str, str]:
    lines = []
    for r, c in itertools.product(range(rows), range(width)):
        if c + 1 < width:
            lines.append(f"Right(C{r}_{c}, C{r}_{c + 1})")
        if r + 1 < rows:
            lines.append(f"Down(C{r}_{c}, C{r + 1}_{c})")
        if rng.random() < 0.3:
            lines.append(f"Obs(C{r}_{c})")
        if rng.random() < 0.05:
            lines.append(f"Forbid(C{r}_{c})")
    return GRID, "\n".join(lines) + "\n"


def alarm(houses: int, rng: np.random.Generator) -> tuple[str, str, list[Any]]:
    lines = [f"In(H{i}, R)" for i in range(houses)]
    calls: list[tuple[int | None, int | None]] = []
    for i in range(houses):
        john = None if rng.random() < 0.4 else int(rng.random() < 0.3)
        mary = None if rng.random() < 0.4 else int(rng.random() < 0.3)
        for name, value in (("JohnCalls", john), ("MaryCalls", mary)):
            if value is not None:
                lines.append(f"{'' if value else '!'}{name}(H{i})")
        calls.append((john, mary))
    return alarm_model(), "\n".join(lines) + "\n", calls


def event_calculus(people: int, steps: int, rng: np.random.Generator) -> tuple[str, str]:
    """Each person starts alive and unloaded at T0; at each later step loads (20 %),
    shoots (15 %) or waits; whether the gun is loaded is observed at a few steps (5 %)."""
    lines = [f"Next(T{t}, T{t + 1})" for t in range(steps - 1)]
    for p in range(people):
        lines += [f"Alive(P{p}, T0)", f"!Loaded(P{p}, T0)"]
        for t in range(steps - 1):
            u = rng.random()
            if u < 0.2:
                lines.append(f"Load(P{p}, T{t})")
            elif u < 0.35:
                lines.append(f"Shoot(P{p}, T{t})")
        for t in range(1, steps):
            if rng.random() < 0.05:
                lines.append(f"{'' if rng.random() < 0.5 else '!'}Loaded(P{p}, T{t})")
    return EVENT_CALCULUS, "\n".join(lines) + "\n"


def _errors(found: dict[str, float], reference: dict[str, float]) -> dict[str, float]:
    diff = np.array([abs(found[k] - reference[k]) for k in reference])
    return {"max": float(diff.max()), "mean": float(diff.mean())}


def _row(result: Any) -> dict[str, Any]:
    d = result.diagnostics
    return {
        "query_atoms": len(result.atoms),
        "components": d.components,
        "largest_component": d.largest_component,
        "eliminated_components": d.eliminated_components,
        "enumerated_components": d.enumerated_components,
        "sampled_components": d.sampled_components,
        "treewidth": d.treewidth,
        "largest_table": d.largest_table,
        "needed_table": d.needed_table,
        "solvers": list(d.solvers),
    }


def run_case(name: str, mln: MLN, evidence: Evidence, query: list[str]) -> dict[str, Any]:
    """Elimination on every component (``exact_max_atoms=0``), timed and checked against
    enumeration (small) or against the samplers ``auto`` used before (large)."""
    small = infer(mln, evidence, query=query).diagnostics.largest_component <= 20

    def eliminate() -> Any:
        return infer(mln, evidence, query=query, method="exact", exact_max_atoms=0)

    result = eliminate()
    timing = timed(eliminate, repeat=3)
    merged = GroundingOptions(merge_formulas=True)  # as infer grounds
    grounding = timed(lambda: ground(mln, evidence, merged), repeat=3)
    row: dict[str, Any] = {"case": name, **_row(result), "elimination_s": timing["median_s"]}
    # (inference minus grounding: the time the solver itself takes, per component)
    solving = max(timing["median_s"] - grounding["median_s"], 0.0)
    row["ground_s"] = grounding["median_s"]
    row["solve_s_per_component"] = solving / max(result.diagnostics.components, 1)
    found = result.marginals()
    if small:

        def enumerate_() -> Any:
            return infer(mln, evidence, query=query, exact_max_table=0)

        row["enumeration_s"] = timed(enumerate_, repeat=3)["median_s"]
        row["error_vs_enumeration"] = _errors(found, enumerate_().marginals())
    else:
        row["auto_s"] = timed(lambda: infer(mln, evidence, query=query), repeat=3)["median_s"]
        started = time.perf_counter()
        sampled = infer(mln, evidence, query=query, exact_max_table=0, seed=1)
        row["sampled_s"] = time.perf_counter() - started
        row["sampled_error_vs_elimination"] = _errors(sampled.marginals(), found)
        row["sampled_warnings"] = len(sampled.diagnostics.warnings)
        row["samplers"] = sampled.diagnostics.samplers
    return row


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="small instances only")
    parser.add_argument("--large", action="store_true", help="add a 5,000 chain, 2,000 tree")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    # load the samplers' compiled kernels once, so no instance's timing includes it
    warm_mln, warm_evidence = _evidence(*chain(30, rng), ["P"], ["Next", "Obs", "Stop"])
    for method in ("gibbs", "mcsat"):
        infer(warm_mln, warm_evidence, query=["P"], method=method, samples=10)
    results = []
    chains = (15, 200, 1000, 5000) if args.large else (15, 200, 1000)
    for n in chains:
        mln, evidence = _evidence(*chain(n, rng), ["P"], ["Next", "Obs", "Stop"])
        results.append(run_case(f"chain-{n}", mln, evidence, ["P"]))
    for n in (15, 300, 2000) if args.large else (15, 300):
        mln, evidence = _evidence(*tree(n, rng), ["P"], ["Parent", "Obs", "Lock"])
        results.append(run_case(f"tree-{n}", mln, evidence, ["P"]))
    widths = (2, 4) if args.quick else (2, 4, 6, 8, 10, 12, 14)
    for rows, width in [(4, 4)] + [(20, w) for w in widths]:
        mln, evidence = _evidence(
            *grid(rows, width, rng), ["P"], ["Right", "Down", "Obs", "Forbid"]
        )
        results.append(run_case(f"grid-{rows}x{width}", mln, evidence, ["P"]))
    # 2 x 7 unknown fluents per person: enumerated; 2 x 199: eliminated (a chain)
    yale = [(3, 8), (2, 200)] if args.quick else [(3, 8), (4, 200)]
    for people, steps in yale + ([(2, 1000)] if args.large else []):
        mln, evidence = _evidence(
            *event_calculus(people, steps, rng), ["Alive", "Loaded"], ["Next", "Load", "Shoot"]
        )
        results.append(run_case(f"yale-{people}x{steps}", mln, evidence, ["Alive", "Loaded"]))
    for houses in (3, 8) if args.quick else (3, 8, 40):
        text, db, calls = alarm(houses, rng)
        query = ["Burglary", "Earthquake", "Alarm", "JohnCalls", "MaryCalls"]
        mln, evidence = _evidence(text, db, query, ["In"])
        row = run_case(f"alarm-{houses}-houses", mln, evidence, query)
        found = infer(mln, evidence, query=query).marginals()
        row["error_vs_network"] = _errors(found, alarm_reference(calls))
        results.append(row)
    path = write_report("exact", results)
    for r in results:
        error = (
            r.get("error_vs_enumeration")
            or r.get("error_vs_network")
            or r.get("sampled_error_vs_elimination")
        )
        against = (
            "enumeration"
            if "error_vs_enumeration" in r
            else "network"
            if "error_vs_network" in r
            else "sampled-vs-exact"
        )
        other = r.get("enumeration_s", r.get("sampled_s", math.nan))
        print(
            f"{r['case']:<18} tw {r['treewidth']:>2}  table {r['largest_table']:>9,}  "
            f"elimination {r['elimination_s'] * 1000:8.1f} ms "
            f"(grounding {r['ground_s'] * 1000:7.1f})  "
            f"({against} {other * 1000:8.1f} ms)  max error {error['max']:.2e}"
        )
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
