"""What callers hand the API: a bare string where a sequence is expected is an
OptionError at once (never split into one-letter names), a single Database is a
sequence of one, and an atom may be spaced in any way wherever it is named."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from mlncla.inference import explain, infer
from mlncla.inference.assumptions import check_world_options
from mlncla.knowledge import CumulativeLearner, LearnerConfig
from mlncla.learning import learn_weights
from mlncla.model import Evidence
from mlncla.model.inputs import canonical_atom
from mlncla.options import OptionError
from mlncla.service import ServiceOptions
from mlncla.store import KnowledgeBase
from mlncla.structure import learn_structure
from mlncla.syntax import database_from_atoms, parse_database, parse_mln

MODEL = parse_mln(
    "HasShape(object, shape)\nHasAffordance(object, action)\n"
    "0.5 HasShape(o, +s) => HasAffordance(o, +a)"
)
TRAIN = parse_database(
    "HasShape(Mug, Cylinder)\nHasAffordance(Mug, Pour)\n"
    "HasShape(Ball, Sphere)\nHasAffordance(Ball, Throw)"
)
SCENE = ["HasShape(Jug, Cylinder)"]
SPELLINGS = [
    "HasAffordance(Jug,Pour)",
    "HasAffordance(Jug, Pour)",
    "  HasAffordance( Jug ,   Pour ) ",
    "HasAffordance (Jug,Pour)",
    'HasAffordance(\tJug,"Pour")',
]


def _learner() -> CumulativeLearner:
    learner = CumulativeLearner.from_mln(MODEL, LearnerConfig(query=("HasAffordance",)))
    learner.learn(evidence=TRAIN)
    return learner


BARE_STRINGS: dict[str, tuple[Callable[[], Any], str]] = {
    "LearnerConfig.query": (
        lambda: LearnerConfig(query="HasAffordance"),
        "LearnerConfig.query must be a sequence of predicate names, got the string 'HasAffordance'",
    ),
    "infer query": (
        lambda: infer(MODEL, [TRAIN], query="HasAffordance"),
        "query must be a sequence of predicate names, atoms or patterns, got the string "
        "'HasAffordance'",
    ),
    "infer evidence": (
        lambda: infer(MODEL, "HasShape(Jug, Cylinder)", query=["HasAffordance"]),
        "evidence must be a sequence of databases, got the string 'HasShape(Jug, Cylinder)'",
    ),
    "database_from_atoms": (
        lambda: database_from_atoms("IsA(Cat,Animal)"),
        "atoms must be a sequence of ground literals, got the string 'IsA(Cat,Animal)'",
    ),
    "learn_weights query": (
        lambda: learn_weights(MODEL, [TRAIN], query="HasAffordance"),
        "query must be a sequence of predicate names, got the string 'HasAffordance'",
    ),
    "learn_weights databases": (
        lambda: learn_weights(MODEL, "HasShape(Mug, Cylinder)", query=["HasAffordance"]),
        "databases must be a sequence of databases, got the string",
    ),
    "learn_structure predicates": (
        lambda: learn_structure(MODEL, [TRAIN], predicates="HasShape"),
        "predicates must be a sequence of predicate names, got the string 'HasShape'",
    ),
    "Evidence.from_databases closed_world": (
        lambda: Evidence.from_databases(MODEL.signature, [TRAIN], closed_world="HasShape"),
        "closed_world must be a sequence of predicate names, got the string 'HasShape'",
    ),
    "check_world_options open_world": (
        lambda: check_world_options(MODEL.signature, [], open_world="HasShape"),
        "open_world must be a sequence of predicate names, got the string 'HasShape'",
    ),
    "learner.learn evidence": (
        lambda: _learner().learn(evidence="HasShape(Cup, Cylinder)"),
        "evidence must be a sequence of databases, got the string 'HasShape(Cup, Cylinder)'",
    ),
    "learner.query evidence": (
        lambda: _learner().query("HasShape(Jug, Cylinder)"),
        "evidence must be a sequence of databases, got the string 'HasShape(Jug, Cylinder)'",
    ),
    "learner.query query": (
        lambda: _learner().query(SCENE, query="HasAffordance"),
        "query must be a sequence of predicate names, got the string 'HasAffordance'",
    ),
    "learner.query closed_world": (
        lambda: _learner().query(SCENE, closed_world="HasShape"),
        "closed_world must be a sequence of predicate names, got the string 'HasShape'",
    ),
    "ServiceOptions.allowed_hosts": (
        lambda: ServiceOptions(allowed_hosts="robot.local"),
        "ServiceOptions.allowed_hosts must be a sequence of names, got the string",
    ),
}


@pytest.mark.parametrize("case", list(BARE_STRINGS))
def test_a_bare_string_is_an_option_error_at_once(case: str) -> None:
    call, message = BARE_STRINGS[case]
    with pytest.raises(OptionError) as caught:
        call()
    assert str(caught.value).startswith(message)
    assert "a string is not split into names" in str(caught.value) or "parse" in str(caught.value)
    assert isinstance(caught.value, ValueError)


def test_the_hint_says_how_to_write_the_sequence() -> None:
    with pytest.raises(OptionError, match=r"hint: write query=\['HasAffordance'\]"):
        LearnerConfig(query="HasAffordance")
    with pytest.raises(OptionError, match=r"hint: parse \.db text with parse_database"):
        _learner().query("HasShape(Jug, Cylinder)")


def test_an_item_of_the_wrong_kind_is_named() -> None:
    with pytest.raises(OptionError, match="item 1 is int 3"):
        infer(MODEL, [TRAIN, 3], query=["HasAffordance"])


def test_a_single_database_is_a_sequence_of_one() -> None:
    assert infer(MODEL, TRAIN, query=["HasShape"]).marginals() == (
        infer(MODEL, [TRAIN], query=["HasShape"]).marginals()
    )
    one = learn_weights(MODEL, TRAIN, query=["HasAffordance"])
    many = learn_weights(MODEL, [TRAIN], query=["HasAffordance"])
    assert list(one.mln.weights) == list(many.mln.weights)
    evidence = Evidence.from_databases(MODEL.signature, TRAIN)
    assert (evidence.values == Evidence.from_databases(MODEL.signature, [TRAIN]).values).all()


def test_atoms_as_strings_are_evidence_for_the_learner() -> None:
    learner = _learner()
    as_atoms = learner.query(SCENE).marginals()
    assert as_atoms == learner.query(parse_database("HasShape(Jug, Cylinder)")).marginals()
    assert as_atoms == learner.query([database_from_atoms(SCENE)]).marginals()


@pytest.mark.parametrize("spelling", SPELLINGS)
def test_every_spelling_names_the_same_atom(spelling: str, tmp_path: Path) -> None:
    assert canonical_atom(spelling) == "HasAffordance(Jug,Pour)"
    learner = _learner()
    result = learner.query(SCENE)
    expected = result.marginals()["HasAffordance(Jug,Pour)"]
    assert result.probability(spelling) == expected
    assert explain(result, spelling).atom == "HasAffordance(Jug,Pour)"
    assert learner.explain(SCENE, spelling).probability == expected
    with KnowledgeBase.create(tmp_path / "robot.kb", MODEL, learner.config) as kb:
        kb.learn(evidence=TRAIN)
        assert kb.query(SCENE).probability(spelling) == expected
        assert kb.explain(SCENE, spelling).atom == "HasAffordance(Jug,Pour)"


def test_an_atom_that_is_not_queried_names_the_close_ones() -> None:
    result = _learner().query(SCENE)
    with pytest.raises(KeyError, match=r"'HasAffordance\(Jog,Pour\)' is not a query atom"):
        result.probability("HasAffordance(Jog, Pour)")
    with pytest.raises(KeyError, match=r"hint: e\.g\. HasAffordance\(Jug,"):
        explain(result, "HasAffordance(Jog, Pour)")
