"""Learning steps of distinct objects for concurrency tests, and a writer process.

``python tests/store/steps.py KB STEPS.json GO`` waits for the file ``GO`` to exist, then
learns every ``.db`` text of ``STEPS.json`` (``{name: text}``) as one step each.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from mlncla.knowledge import KnowledgeList, LearnerConfig, learning_step
from mlncla.model.evidence import Database, GroundLiteral
from mlncla.syntax import format_database, load_database, parse_database

CONFIG = LearnerConfig(strategy="balanced", query=("HasAffordance",))


def step_texts(zhu2014: Path, writers: int, steps: int, size: int = 5) -> list[dict[str, str]]:
    """For each writer, ``steps`` databases of ``size`` training objects each, renamed so
    that every object of every step is a new constant (``Apple_w1s2``)."""
    train = load_database(zhu2014 / "train.db")
    objects = list(dict.fromkeys(lit.args[0] for lit in train.literals))
    plans = []
    slot = 0
    for writer in range(writers):
        plan = {}
        for step in range(steps):
            chosen = {objects[(slot * size + k) % len(objects)] for k in range(size)}
            slot += 1
            suffix = f"_w{writer}s{step}"
            literals = tuple(
                GroundLiteral(lit.predicate, (lit.args[0] + suffix, *lit.args[1:]), lit.truth)
                for lit in train.literals
                if lit.args[0] in chosen
            )
            plan[f"w{writer}s{step}.db"] = format_database(Database(literals))
        plans.append(plan)
    return plans


def objects_of(text: str) -> set[str]:
    return {lit.args[0] for lit in parse_database(text).literals}


def serial_replay(
    initial: KnowledgeList, order: list[str], texts: dict[str, str]
) -> list[KnowledgeList]:
    """The knowledge after each step when the named steps are learned one after another."""
    states = []
    knowledge = initial
    for name in order:
        knowledge, _ = learning_step(knowledge, CONFIG, None, [parse_database(texts[name])])
        states.append(knowledge)
    return states


def _main(kb_path: str, steps_path: str, go: str) -> None:
    from mlncla.store import KnowledgeBase

    plan = json.loads(Path(steps_path).read_text())
    with KnowledgeBase.open(kb_path) as kb:
        deadline = time.monotonic() + 60
        while not Path(go).exists() and time.monotonic() < deadline:
            time.sleep(0.005)
        for name, text in plan.items():
            kb.learn(evidence=[parse_database(text, path=name)], inputs={name: text})


if __name__ == "__main__":
    _main(*sys.argv[1:4])
