"""The ground atom table is sized before it is allocated; out of memory is a typed error."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from mlncla.errors import GroundingLimitError, MlnclaError, OutOfMemoryError
from mlncla.grounding import GroundingOptions
from mlncla.inference import infer
from mlncla.learning import learn_weights
from mlncla.model import Evidence
from mlncla.model.evidence import MAX_GROUND_ATOMS
from mlncla.model.signature import Domain, PredicateDecl, Signature
from mlncla.options import OptionError
from mlncla.syntax import parse_database, parse_mln

SMALL = "p = {A, B}\nS(p)\nC(p)\n1.5 !S(x) v C(x)\n"


def test_the_default_atom_limit_is_the_grounding_options_default() -> None:
    assert GroundingOptions().max_atoms == MAX_GROUND_ATOMS == 200_000_000


def test_an_atom_table_above_the_limit_names_the_predicate_count_and_option() -> None:
    mln = parse_mln(SMALL)
    with pytest.raises(GroundingLimitError) as info:
        Evidence.from_databases(mln.signature, [], query=["C"], max_atoms=3)
    text = str(info.value)
    assert isinstance(info.value, ValueError)
    assert "the ground atom table would hold 4 ground atoms" in text
    assert "above the limit of 3 ground atoms" in text
    assert "largest: S(p) with 2" in text
    assert "GroundingOptions(max_atoms=...)" in text and "--max-ground-atoms N" in text


def test_atom_counts_do_not_overflow() -> None:
    # 100,000^4 = 1e20 atoms, beyond int64: counted exactly, not wrapped around
    constants = tuple(f"C{i}" for i in range(100_000))
    signature = Signature((Domain("t", constants, True),), (PredicateDecl("R", ("t",) * 4),))
    with pytest.raises(GroundingLimitError) as info:
        Evidence.from_databases(signature, [])
    assert "100,000,000,000,000,000,000 ground atoms" in str(info.value)


def test_infer_takes_the_atom_limit_from_its_grounding_options() -> None:
    mln = parse_mln(SMALL)
    db = parse_database("S(A)\n")
    with pytest.raises(GroundingLimitError, match="limit of 3 ground atoms"):
        infer(mln, [db], query=["C"], grounding=GroundingOptions(max_atoms=3))
    result = infer(mln, [db], query=["C"], grounding=GroundingOptions(max_atoms=4))
    assert result.probability("C(A)") == pytest.approx(1 / (1 + np.exp(-1.5)))


def test_learning_takes_the_atom_limit_from_its_options() -> None:
    mln = parse_mln(SMALL)
    db = parse_database("S(A)\nC(A)\n")
    with pytest.raises(GroundingLimitError, match="limit of 3 ground atoms"):
        learn_weights(mln, [db], query=["C"], max_ground_atoms=3)
    assert learn_weights(mln, [db], query=["C"], max_ground_atoms=4).converged


def test_the_atom_limit_is_validated() -> None:
    with pytest.raises(OptionError, match="max_atoms"):
        GroundingOptions(max_atoms=0)


@pytest.mark.parametrize(
    ("module", "name", "stage"),
    [
        ("mlncla.grounding.ground", "merge_factors", "grounding"),
        ("mlncla.inference.engine", "find_components", "inference"),
    ],
)
def test_memory_error_in_inference_becomes_a_typed_error(
    module: str, name: str, stage: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    def exhausted(*_args: object, **_kwargs: object) -> np.ndarray:
        raise MemoryError("Unable to allocate 12.0 GiB for an array")

    monkeypatch.setattr(importlib.import_module(module), name, exhausted)
    mln = parse_mln(SMALL)
    with pytest.raises(OutOfMemoryError) as info:
        infer(mln, [], query=["C"])
    assert isinstance(info.value, MlnclaError) and isinstance(info.value, MemoryError)
    text = str(info.value)
    assert text.startswith(f"out of memory during {stage} (Unable to allocate 12.0 GiB")
    assert "--max-ground-literals" in text  # the way to be refused up front instead


def test_memory_error_in_learning_becomes_a_typed_error(monkeypatch: pytest.MonkeyPatch) -> None:
    import mlncla.learning.learn as learning

    def exhausted(*_args: object, **_kwargs: object) -> object:
        raise MemoryError

    monkeypatch.setattr(learning, "training_worlds", exhausted)
    mln = parse_mln(SMALL)
    with pytest.raises(OutOfMemoryError, match="out of memory during weight learning"):
        learn_weights(mln, [parse_database("S(A)\nC(A)\n")], query=["C"])
