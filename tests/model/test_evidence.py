from __future__ import annotations

import math

import numpy as np
import pytest

from mlncla.errors import SemanticError
from mlncla.model import AtomIndex, Evidence
from mlncla.syntax import parse_database, parse_mln

MODEL = """
person = {Anna, Bob, Chris}
Smokes(person)
Cancer(person)
Friends(person, person)
1.5 Smokes(x) => Cancer(x)
"""


def _evidence(db: str, **options: object) -> Evidence:
    mln = parse_mln(MODEL)
    return Evidence.from_databases(mln.signature, [parse_database(db)], **options)  # type: ignore[arg-type]


def test_closed_world_for_predicates_in_evidence() -> None:
    ev = _evidence("Friends(Anna, Bob)\nSmokes(Anna)\n")
    assert ev.counts("Friends") == {"true": 1, "false": 8, "unknown": 0}
    assert ev.counts("Smokes") == {"true": 1, "false": 2, "unknown": 0}
    assert ev.counts("Cancer") == {"true": 0, "false": 0, "unknown": 3}


def test_query_predicates_are_open_but_keep_listed_atoms() -> None:
    ev = _evidence("Smokes(Anna)\n!Smokes(Bob)\n", query=["Smokes"])
    index = ev.index
    assert ev.values[index.atom_id("Smokes", ("Anna",))] == 1
    assert ev.values[index.atom_id("Smokes", ("Bob",))] == 0
    assert ev.values[index.atom_id("Smokes", ("Chris",))] == -1
    assert "Smokes" not in ev.closed_world


def test_unknown_marker_and_overrides() -> None:
    ev = _evidence("Friends(Anna, Bob)\n?Friends(Bob, Anna)\n")
    assert ev.values[ev.index.atom_id("Friends", ("Bob", "Anna"))] == -1
    opened = _evidence("Friends(Anna, Bob)\n", open_world=["Friends"])
    assert opened.counts("Friends") == {"true": 1, "false": 0, "unknown": 8}
    closed = _evidence("", closed_world=["Cancer"])
    assert closed.counts("Cancer")["false"] == 3


def test_open_and_closed_override_conflict() -> None:
    with pytest.raises(SemanticError, match="both open and closed world: Cancer"):
        _evidence("", open_world=["Cancer"], closed_world=["Cancer"])


def test_evidence_values_are_read_only() -> None:
    ev = _evidence("Smokes(Anna)\n")
    with pytest.raises(ValueError):
        ev.values[0] = 0


def test_open_domain_grows_from_evidence() -> None:
    mln = parse_mln("Likes(person, food)\n0.5 Likes(x, Pizza)\n")
    assert mln.signature.domain("food").constants == ("Pizza",)
    ev = Evidence.from_databases(mln.signature, [parse_database("Likes(Ann, Soup)\n")])
    assert ev.signature.domain("food").constants == ("Pizza", "Soup")
    assert ev.signature.domain("person").constants == ("Ann",)


def test_atom_index_round_trips_every_atom() -> None:
    mln = parse_mln(MODEL)
    index = AtomIndex(mln.signature)
    assert index.size == 3 + 3 + 9
    for atom_id in range(index.size):
        name, args = index.atom(atom_id)
        assert index.atom_id(name, args) == atom_id
    assert index.format_atom(index.atom_id("Friends", ("Chris", "Anna"))) == "Friends(Chris,Anna)"
    with pytest.raises(IndexError):
        index.atom(index.size)


def test_values_are_int8() -> None:
    assert _evidence("Smokes(Anna)\n").values.dtype == np.int8


OPEN_MODEL = "p = {A, B}\nF(p)\nC(p)\n1 F(x) => C(x)\n"
# F(B) unknown: P(C(B)) = 2e / (3e + 1); were F(B) false, the formula would hold and P = 0.5.
OPEN_ANSWER = 2 * math.e / (3 * math.e + 1)


def _open_evidence():  # type: ignore[no-untyped-def]
    mln = parse_mln(OPEN_MODEL)
    db = parse_database("F(A)\n")
    return mln, Evidence.from_databases(mln.signature, [db], open_world=["F"])


def test_infer_keeps_open_world_settings_of_an_evidence() -> None:
    from mlncla.inference import infer

    mln, evidence = _open_evidence()
    assert evidence.open_world == frozenset({"F"})
    result = infer(mln, evidence, query=["C"])
    assert result.probability("C(B)") == pytest.approx(OPEN_ANSWER, abs=1e-12)


def test_cumulative_learner_query_keeps_world_settings() -> None:
    from mlncla.knowledge import CumulativeLearner, LearnerConfig

    mln, evidence = _open_evidence()
    learner = CumulativeLearner.from_mln(mln, LearnerConfig(query=("C",)))
    result = learner.query(evidence)
    assert result.probability("C(B)") == pytest.approx(OPEN_ANSWER, abs=1e-12)


def test_format_atoms_equals_format_atom_one_by_one() -> None:
    mln = parse_mln(
        "p = {A, B, C}\nq = {X, Y}\nEmpty(q)\nSmokes(p)\nFriends(p, p)\nHas(p, q)\n1 Smokes(x)\n"
    )
    evidence = Evidence.from_databases(mln.signature, [parse_database("Smokes(C)\n")])
    index = evidence.index
    ids = np.random.default_rng(0).permutation(index.size)
    assert index.format_atoms(ids) == [index.format_atom(int(i)) for i in ids]
    with pytest.raises(IndexError):
        index.format_atoms(np.array([index.size]))
