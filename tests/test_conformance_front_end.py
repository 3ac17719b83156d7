"""Every conformance case and the bundled dataset parse, validate and round-trip."""

from __future__ import annotations

import filecmp
import json
from pathlib import Path

import pytest

from mlncla.errors import UndeclaredPredicateError
from mlncla.model import Evidence
from mlncla.syntax import (
    format_database,
    format_mln,
    load_database,
    load_mln,
    parse_database,
    parse_mln,
)
from tests.conftest import GOLDEN, SHARED, conformance_cases

CASES = conformance_cases()
ERROR_CASES = {"undeclared_predicate"}


def _databases(case: Path) -> list[Path]:
    return sorted(case.glob("*.db"))


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_case_parses_validates_and_round_trips(case: Path) -> None:
    mln = load_mln(case / "model.mln")
    assert parse_mln(format_mln(mln)) == mln
    databases = [load_database(p) for p in _databases(case)]
    for db in databases:
        assert parse_database(format_database(db)) == db
    expected = json.loads((case / "expected.json").read_text())
    if case.name in ERROR_CASES:
        with pytest.raises(UndeclaredPredicateError):
            Evidence.from_databases(mln.signature, databases, query=expected["query"])
        return
    evidence = Evidence.from_databases(mln.signature, databases, query=expected.get("query", ()))
    for atom in expected.get("marginals", {}):
        name, args = atom[:-1].split("(")
        atom_id = evidence.index.atom_id(name, tuple(args.split(",")))
        assert evidence.values[atom_id] == -1, f"{atom} should be unknown"


def test_undeclared_predicate_suggests_smokes() -> None:
    case = GOLDEN / "undeclared_predicate"
    mln = load_mln(case / "model.mln")
    db = load_database(case / "evidence.db")
    with pytest.raises(UndeclaredPredicateError) as info:
        Evidence.from_databases(mln.signature, [db])
    text = str(info.value)
    assert text.startswith(f"{case / 'evidence.db'}:1:1: predicate 'Smoke' is not declared")
    assert "did you mean 'Smokes'?" in text
    assert "    Smoke(Anna)\n    ^~~~~" in text


def test_hard_violated_case_parses() -> None:
    # The error itself (evidence violates a hard formula) is raised by grounding.
    case = GOLDEN / "hard_violated"
    mln = load_mln(case / "model.mln")
    assert mln.hard.tolist() == [True]


def test_affordance_mln_expands_to_1414_formulas(zhu2014: Path) -> None:
    mln = load_mln(zhu2014 / "affordance.mln")
    assert len(mln) == 1414
    assert mln.template_sizes() == (330, 495, 60, 45, 484)
    assert parse_mln(format_mln(mln)) == mln
    tautologies = [
        f for f in mln.formulas if f.template == 4 and f.binding[0][1] == f.binding[1][1]
    ]
    assert len(tautologies) == 22


def test_affordance_databases_validate_and_round_trip(zhu2014: Path) -> None:
    mln = load_mln(zhu2014 / "affordance.mln")
    counts = {"train.db": 507, "test.db": 176, "test_truth.db": 88}
    for name, expected in counts.items():
        db = load_database(zhu2014 / name)
        assert len(db) == expected
        assert parse_database(format_database(db)) == db
    train = load_database(zhu2014 / "train.db")
    evidence = Evidence.from_databases(mln.signature, [train])
    assert len(evidence.signature.domain("object")) == 40
    assert evidence.counts("HasAffordance")["true"] == 170
    assert len(mln.with_signature(evidence.signature)) == 1414


@pytest.mark.skipif(not SHARED.is_dir(), reason="../shared is not beside this checkout")
def test_bundled_copies_match_shared() -> None:
    pairs = [(GOLDEN, SHARED / "conformance")]
    pairs.append(
        (Path(__file__).parents[1] / "src/mlncla/datasets/zhu2014", SHARED / "datasets/zhu2014")
    )
    for ours, theirs in pairs:
        for path in theirs.rglob("*"):
            if path.is_file():
                copy = ours / path.relative_to(theirs)
                assert copy.is_file(), f"{copy} missing"
                assert filecmp.cmp(path, copy, shallow=False), f"{copy} differs from {path}"
