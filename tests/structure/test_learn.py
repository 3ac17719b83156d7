"""learn_structure: the planted rule is recovered from unit clauses, the affordance data
yields property -> affordance clauses, options and inputs are validated."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mlncla.errors import EvidenceError, UndeclaredPredicateError
from mlncla.experiments import roc_auc
from mlncla.inference import infer
from mlncla.model.mln import MLN
from mlncla.options import OptionError
from mlncla.structure import StructureError, StructureOptions, learn_structure
from mlncla.structure.clauses import Clause
from mlncla.syntax import (
    format_mln,
    load_database,
    load_evidence,
    load_mln,
    parse_database,
    parse_mln,
)
from tests.structure.planted import MODEL, PLANTED, PLANTED_WEIGHT, sample_world

# Spread of the learned planted weight over 40 samples of this design (100 people x
# 100 items): mean 2.05, standard deviation 0.46; three of them bound the error. A
# spurious clause fits noise: over the same 40 samples its |weight| stayed below 1.01
# and its gain below a tenth of the planted rule's.
WEIGHT_TOLERANCE = 3 * 0.46
SPURIOUS_WEIGHT = 1.5
SPURIOUS_GAIN_RATIO = 0.2

SMOKERS = """Smokes(person)
Cancer(person)
Friends(person, person)
"""
PEOPLE = {"Anna": (1, 1), "Bob": (1, 1), "Chris": (1, 1), "Dan": (1, 0)}
PEOPLE |= {"Eve": (0, 0), "Fay": (0, 1), "Gus": (0, 0), "Hal": (0, 0)}


def _smokers_db() -> str:
    return (
        "".join(
            f"{'' if s else '!'}Smokes({p})\n{'' if c else '!'}Cancer({p})\n"
            for p, (s, c) in PEOPLE.items()
        )
        + "Friends(Anna, Bob)\nFriends(Bob, Anna)\nFriends(Eve, Gus)\n"
    )


def _added(result_mln: MLN, count: int) -> list[Clause]:
    templates = result_mln.templates[len(result_mln.templates) - count :]
    return [c.canonical() for t in templates if (c := Clause.from_formula(t.formula))]


@pytest.mark.parametrize("seed", range(5))
def test_planted_rule_is_found_from_unit_clauses(seed: int) -> None:
    database = sample_world(np.random.default_rng(seed))
    planted = Clause.from_formula(parse_mln(MODEL + PLANTED + "\n").templates[0].formula)
    assert planted is not None
    # The rule has three literals over two variables; the caps keep the search to seconds.
    result = learn_structure(parse_mln(MODEL), [database], max_literals=3, max_variables=2)
    clauses = _added(result.mln, len(result.clauses))
    assert clauses and clauses[0].equivalent(planted), [c.formula for c in result.clauses]
    rule = result.clauses[0]
    assert abs(rule.weight - PLANTED_WEIGHT) <= WEIGHT_TOLERANCE
    for clause in result.clauses[1:]:
        assert abs(clause.weight) < SPURIOUS_WEIGHT, clause
        assert clause.gain < SPURIOUS_GAIN_RATIO * rule.gain, clause


def test_affordance_data_gives_property_to_affordance_clauses(zhu2014: Path) -> None:
    declared = load_mln(zhu2014 / "affordance.mln")
    mln = MLN.from_templates(declared.signature, [])
    train = load_database(zhu2014 / "train.db")
    result = learn_structure(mln, [train], query=["HasAffordance"], penalty=0.001, max_literals=2)
    properties = {"IsA", "HasVisualAttribute", "HasWeight", "HasSize"}
    found = [
        c
        for c in _added(result.mln, len(result.clauses))
        if {lit.predicate for lit in c.literals} & properties
        and any(lit.predicate == "HasAffordance" for lit in c.literals)
    ]
    assert len(found) >= 10
    assert result.score > result.initial_score
    again = parse_mln(format_mln(result.mln, expand=True))
    evidence = load_evidence(again, [zhu2014 / "test.db"], query=["HasAffordance"])
    marginals = infer(again, evidence, query=["HasAffordance"])
    truth = {
        f"{lit.predicate}({','.join(lit.args)})"
        for lit in load_database(zhu2014 / "test_truth.db").literals
    }
    auc = roc_auc([n in truth for n in marginals.names()], marginals.probabilities)
    assert auc > 0.8  # 0.833 (bench_structure.py); chance is 0.5


def test_result_layout_and_weights() -> None:
    mln = parse_mln(SMOKERS + "1.5 Friends(x, y) => Friends(y, x)\n")
    result = learn_structure(mln, [parse_database(_smokers_db())], predicates=["Smokes", "Cancer"])
    learned = result.mln
    assert learned.templates[0].formula == mln.templates[0].formula
    # Friends is not searched: its formula keeps its weight, no clause mentions it.
    assert learned.weights[0] == 1.5
    added = _added(learned, len(result.clauses))
    assert added and all(lit.predicate in ("Smokes", "Cancer") for c in added for lit in c.literals)
    tail = learned.weights[len(learned) - len(result.clauses) :]
    np.testing.assert_allclose(tail, [c.weight for c in result.clauses])
    assert result.trace[0] == result.initial_score and result.trace[-1] == result.score
    assert result.wall_time > 0 and result.candidates > 0


def test_hard_formulas_stay_hard_and_max_clauses_and_progress() -> None:
    mln = parse_mln(SMOKERS + "Friends(x, y) => Friends(y, x).\n")
    db = parse_database(_smokers_db().replace("Friends(Eve, Gus)\n", ""))
    calls: list[tuple[int, float]] = []
    result = learn_structure(
        mln, [db], max_clauses=1, prune=False, progress=lambda n, s: calls.append((n, s))
    )
    assert len(result.clauses) == 1 and [n for n, _ in calls] == [1]
    assert result.mln.hard[0] and result.mln.templates[0].hard


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"beam_size": 0}, "beam_size must be an integer >= 1, got 0"),
        ({"max_literals": 2.5}, "max_literals must be an integer >= 1, got 2.5"),
        ({"penalty": -0.1}, "penalty must be a number >= 0, got -0.1"),
        ({"prior_stdev": 0}, "prior_stdev must be a number > 0 or None, got 0"),
        ({"folds": 1}, "folds must be an integer >= 2, got 1"),
        ({"max_scored": 0}, "max_scored must be an integer >= 1 or None, got 0"),
        ({"max_clauses": 0}, "max_clauses must be an integer >= 1 or None, got 0"),
        (
            {"pll_weighting": "atoms"},
            "pll_weighting must be one of 'predicate', 'none', got 'atoms'",
        ),
    ],
)
def test_bad_options(options: dict[str, object], message: str) -> None:
    with pytest.raises(OptionError, match="^StructureOptions." + message.replace("(", r"\(")):
        StructureOptions(**options)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=message.split(",")[0]):
        learn_structure(parse_mln(SMOKERS), [parse_database(_smokers_db())], **options)  # type: ignore[arg-type]


def test_bad_predicates_and_data() -> None:
    mln = parse_mln(SMOKERS)
    db = parse_database(_smokers_db())
    with pytest.raises(
        UndeclaredPredicateError, match="'Smoke' is not declared; did you mean 'Smokes'"
    ):
        learn_structure(mln, [db], predicates=["Smoke"])
    with pytest.raises(
        StructureError, match="query predicate 'Friends' is not among the predicates"
    ):
        learn_structure(mln, [db], predicates=["Smokes", "Cancer"], query=["Friends"])
    with pytest.raises(StructureError, match="needs at least one predicate"):
        learn_structure(mln, [db], predicates=[])
    with pytest.raises(EvidenceError, match="must be fully observed"):
        learn_structure(mln, [parse_database("?Smokes(Anna)\n")])
