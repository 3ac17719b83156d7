"""The experiment tables ``mlncla experiment`` prints beside the mean AUC: paired
differences, and how the marginals move (changes and crossings of 0.5)."""

from __future__ import annotations

from typing import Any

__all__ = ["marginals_table", "paired_table", "study_paired_tables"]


def _grid(title: str, head: list[str], rows: list[list[str]]) -> list[str]:
    widths = [max(len(head[i]), *(len(r[i]) for r in rows)) for i in range(len(head))]

    def line(cells: list[str]) -> str:
        first = f"{cells[0]:<{widths[0]}}"
        rest = (f"{c:>{w}}" for c, w in zip(cells[1:], widths[1:], strict=True))
        return "  ".join([first, *rest])

    return [title, line(head), *(line(row) for row in rows)]


def paired_table(
    results: dict[str, Any],
    keys: tuple[str, ...] = ("step",),
    name: str = "paired",
    what: str = "AUC",
    form: str = "+.4f",
) -> str:
    """Per group of ``keys`` (rows) and learner (columns): the mean difference of ``what``
    from the first learner over the shared runs (the table ``name`` of the results), and
    in how many runs it is higher / equal / lower."""
    paired = results.get(name) or []
    if not paired:
        return ""
    learners = list(dict.fromkeys(r["learner"] for r in paired))
    groups = list(dict.fromkeys(tuple(r[k] for k in keys) for r in paired))
    if keys == ("step",):
        groups.sort()
    cell = {(r["learner"], tuple(r[k] for k in keys)): r for r in paired}
    rows = []
    for group in groups:
        row = [" ".join(str(g) for g in group)]
        for learner in learners:
            found = cell.get((learner, group))
            row.append(
                f"{found['mean']:{form}} ({found['higher']}/{found['equal']}/{found['lower']})"
                if found
                else "-"
            )
        rows.append(row)
    title = (
        f"paired {what} difference from {paired[0]['reference']} (runs higher/equal/lower; "
        f"95% intervals in {name}.csv):"
    )
    return "\n".join(_grid(title, [" ".join(keys), *learners], rows))


STUDY_PAIRED = (
    ("paired", "AUC", "+.4f"),
    ("cll_paired", "CLL", "+.4f"),
    ("time_paired", "step wall time (s)", "+.4f"),
    ("cpu_paired", "step CPU time (s)", "+.4f"),
    ("memory_paired", "peak memory (MiB)", "+.1f"),
)


def study_paired_tables(results: dict[str, Any], keys: tuple[str, ...]) -> str:
    """Every paired table of a study's results (AUC, and CLL, time or memory if any)."""
    tables = (paired_table(results, keys, *spec) for spec in STUDY_PAIRED)
    return "\n".join(table for table in tables if table)


def marginals_table(results: dict[str, Any]) -> str:
    """Mean |Δp| per learner (with the paired difference from the first), and per pair
    the first step across 0.5 (runs that cross, their mean step) and how it compares
    with the first learner's, run by run."""
    volatility = results.get("pair_volatility") or []
    crossing = results.get("crossing_summary") or []
    if not volatility:
        return ""
    paired = {r["learner"]: r for r in results.get("volatility_paired", []) if r["pair"] == "all"}
    rows = []
    for r in volatility:
        d = paired.get(r["learner"])
        difference = f"{d['mean']:+.3f} ({d['low']:+.3f} to {d['high']:+.3f})" if d else "-"
        rows.append(
            [r["learner"], f"{r['mean']:.3f}", f"{r['low']:.3f}-{r['high']:.3f}", difference]
        )
    lines = _grid(
        "mean |dp| from one step to the next (runs x pairs); paired: minus the first "
        "learner's, per run:",
        ["learner", "mean", "95% interval", "paired difference"],
        rows,
    )
    learners = list(dict.fromkeys(r["learner"] for r in crossing))
    groups = list(dict.fromkeys((r["pair"], r["start_side"]) for r in crossing))
    cell = {(r["learner"], r["pair"], r["start_side"]): r for r in crossing}
    steps, versus = [], []
    for pair, side in groups:
        members = [cell.get((name, pair, side)) for name in learners]
        runs = next(str(m["runs"]) for m in members if m)
        steps.append(
            [pair, side, runs]
            + [
                "-" if not m else f"{m['crossed']} @{m['mean_step']:.2f}" if m["crossed"] else "0"
                for m in members
            ]
        )
        versus.append(
            [pair, side, runs]
            + [
                f"{m['same']}/{m['later']}/{m['earlier']}/{m['neither']}" if m else "-"
                for m in members
            ]
        )
    if crossing:
        head = ["pair", "start", "runs", *learners]
        lines += _grid(
            "first step across 0.5 from step 1's side (runs that cross @ their mean step):",
            head,
            steps,
        )
        lines += _grid(
            f"crossing vs {crossing[0]['reference']}, run by run (same/later/earlier/neither; "
            "later includes never):",
            head,
            versus,
        )
    return "\n".join(lines)
