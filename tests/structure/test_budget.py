"""Structure search is bounded by counts, never by time: the same data and options give
the same clauses and weights whatever the machine's load."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from mlncla.knowledge import CumulativeLearner, LearnerConfig
from mlncla.model import MLN
from mlncla.structure import learn_structure
from mlncla.syntax import format_formula, load_mln, parse_database, parse_mln

OBJECTS = 5  # training objects per step: enough for clauses, small enough to be quick
BUDGET = 300  # candidates: stops these searches before they end on their own
FORMULA = "HasSize(o,+s) => HasAffordance(o,+a)"  # one category, two predicates to search
BUSY_LOOP = "while True: pass"


def _declarations(zhu2014: Path) -> MLN:
    bare = load_mln(zhu2014 / "affordance.mln")
    return MLN.from_templates(bare.signature, [])


def _objects(zhu2014: Path, count: int) -> str:
    blocks = (zhu2014 / "train.db").read_text().split("\n\n")[1:]  # after the header
    return "\n\n".join(blocks[:count]) + "\n"


def test_the_count_budget_stops_the_search_early(zhu2014: Path) -> None:
    mln, data = _declarations(zhu2014), parse_database(_objects(zhu2014, OBJECTS))
    options = {"predicates": ["HasSize", "HasAffordance"], "max_literals": 3}
    unlimited = learn_structure(mln, [data], **options)
    bounded = learn_structure(mln, [data], max_scored=BUDGET, **options)
    assert BUDGET <= bounded.candidates < unlimited.candidates
    assert bounded.iterations < unlimited.iterations
    assert len(bounded.clauses) < len(unlimited.clauses)


def _structure_step(zhu2014: Path) -> tuple[tuple[str, ...], list[str], list[float]]:
    text = (zhu2014 / "affordance.mln").read_text()
    declarations = [line for line in text.splitlines() if "=>" not in line]
    config = LearnerConfig(query=("HasAffordance",), structure_max_scored=BUDGET)
    learner = CumulativeLearner.from_mln(parse_mln("\n".join([*declarations, FORMULA])), config)
    data = parse_database(_objects(zhu2014, OBJECTS))
    learner.learn(evidence=data)
    report = learner.learn(evidence=data)  # nothing unknown: a structure step
    assert report.mode == "structure"
    mln = learner.to_mln()
    texts = [format_formula(f.formula) for f in mln.formulas]
    return report.clauses_added, texts, [float(w) for w in mln.weights]


def test_a_structure_step_learns_the_same_kb_under_cpu_load(zhu2014: Path) -> None:
    quiet = _structure_step(zhu2014)
    hog = subprocess.Popen([sys.executable, "-c", BUSY_LOOP])
    try:
        loaded = _structure_step(zhu2014)
    finally:
        hog.kill()
        hog.wait()
    assert quiet[0] and quiet[0] == loaded[0]  # clauses were added: the same ones
    assert quiet[1] == loaded[1]
    assert np.array_equal(quiet[2], loaded[2])


def test_a_stored_configuration_with_a_time_budget_still_loads() -> None:
    from dataclasses import asdict

    stored = asdict(LearnerConfig(structure_max_scored=7)) | {"structure_time_budget": 2.0}
    del stored["structure_max_scored"]
    config = LearnerConfig.from_stored(stored)
    assert config.structure_max_scored == LearnerConfig().structure_max_scored
    assert LearnerConfig.from_stored(asdict(LearnerConfig(structure_max_scored=7))) == (
        LearnerConfig(structure_max_scored=7)
    )
