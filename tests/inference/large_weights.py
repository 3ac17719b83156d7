"""The large-weight friends & smokers model on which a badly mixing MC-SAT goes wrong.

Clausal weights 9, 6.6, 6.6 and -3 (near-deterministic implications), a random symmetric
Friends graph of the given mean degree, Smokes observed (true or false with equal
probability) for a fraction of the people; query Smokes and Cancer. Shared by the tests
and ``benchmarks/bench_mcsat.py``.
"""

from __future__ import annotations

import numpy as np

from mlncla.model import Evidence
from mlncla.model.mln import MLN
from mlncla.syntax import parse_database, parse_mln

__all__ = ["LARGE_WEIGHTS", "friends_smokers"]

LARGE_WEIGHTS = """person = {%s}
Smokes(person)
Cancer(person)
Friends(person, person)
9 !Smokes(x) v Cancer(x)
6.6 !Friends(x, y) v !Smokes(x) v Smokes(y)
6.6 !Friends(x, y) v Smokes(x) v !Smokes(y)
-3 Cancer(x)
"""


def friends_smokers(
    people: int, *, degree: float = 5.0, observed: float = 0.3, seed: int = 0
) -> tuple[MLN, Evidence]:
    """The model and evidence for ``people`` people (see the module docstring)."""
    rng = np.random.default_rng(seed)
    names = [f"P{i}" for i in range(people)]
    mln = parse_mln(LARGE_WEIGHTS % ", ".join(names))
    pairs = set()
    target = round(people * degree / 2)
    while len(pairs) < target:
        a, b = (int(v) for v in rng.choice(people, size=2, replace=False))
        pairs.add((min(a, b), max(a, b)))
    lines = []
    for a, b in sorted(pairs):
        lines += [f"Friends(P{a}, P{b})", f"Friends(P{b}, P{a})"]
    for p in rng.choice(people, size=round(observed * people), replace=False):
        lines.append(f"{'' if rng.random() < 0.5 else '!'}Smokes(P{int(p)})")
    database = parse_database("\n".join(lines) + "\n")
    evidence = Evidence.from_databases(mln.signature, [database], query=["Smokes", "Cancer"])
    return mln, evidence
