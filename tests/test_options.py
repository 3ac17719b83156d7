"""Every entry point: a wrong option raises OptionError, in one sentence shape."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from mlncla.errors import MlnclaError
from mlncla.grounding import GroundingOptions, ground
from mlncla.inference import InferenceOptions, infer
from mlncla.knowledge import CumulativeLearner, LearnerConfig
from mlncla.learning import LearningOptions, learn_weights
from mlncla.model import Evidence
from mlncla.options import OptionError
from mlncla.store import KnowledgeBase, StoreOptions
from mlncla.structure import StructureOptions, learn_structure
from mlncla.syntax import parse_database, parse_mln

MODEL = "p = {A, B}\nSmokes(p)\nCancer(p)\n1 Smokes(x) => Cancer(x)\n"
DB = "Smokes(A)\nCancer(A)\n!Smokes(B)\n!Cancer(B)\n"
SHAPE = re.compile(r"^(\w+)\.(\w+) must be .+, got .+$")


def _call(entry: str, **bad: Any) -> None:
    mln, db = parse_mln(MODEL), parse_database(DB)
    if entry == "infer":
        infer(mln, [db], query=["Cancer"], **bad)
    elif entry == "learn_weights":
        learn_weights(mln, [db], query=["Cancer"], **bad)
    elif entry == "learn_structure":
        learn_structure(mln, [db], **bad)
    elif entry == "ground":
        ground(mln, Evidence.from_databases(mln.signature, [db]), GroundingOptions(**bad))
    else:
        raise AssertionError(entry)


@pytest.mark.parametrize(
    ("entry", "bad", "owner", "name"),
    [
        ("infer", {"method": "mc-sat"}, "InferenceOptions", "method"),
        ("infer", {"samples": 0}, "InferenceOptions", "samples"),
        ("infer", {"chains": 2.5}, "InferenceOptions", "chains"),
        ("learn_weights", {"method": "bayes"}, "LearningOptions", "method"),
        ("learn_weights", {"prior_stdev": -1.0}, "LearningOptions", "prior_stdev"),
        ("learn_weights", {"prior_mean": "stored"}, "LearningOptions", "prior_mean"),
        ("learn_weights", {"max_iterations": 0}, "LearningOptions", "max_iterations"),
        ("learn_structure", {"beam_size": 0}, "StructureOptions", "beam_size"),
        ("learn_structure", {"pll_weighting": "atoms"}, "StructureOptions", "pll_weighting"),
        ("ground", {"max_literals": -1}, "GroundingOptions", "max_literals"),
    ],
)
def test_a_bad_value_names_owner_option_allowed_and_given(
    entry: str, bad: dict[str, Any], owner: str, name: str
) -> None:
    with pytest.raises(OptionError) as raised:
        _call(entry, **bad)
    match = SHAPE.match(raised.value.message)
    assert match is not None, raised.value.message
    assert match.groups() == (owner, name)
    assert raised.value.message.endswith(f"got {bad[name]!r}")
    assert isinstance(raised.value, MlnclaError) and isinstance(raised.value, ValueError)


@pytest.mark.parametrize(
    ("entry", "owner"),
    [
        ("infer", "InferenceOptions"),
        ("learn_weights", "LearningOptions"),
        ("learn_structure", "StructureOptions"),
    ],
)
def test_an_unknown_option_names_the_closest(entry: str, owner: str) -> None:
    with pytest.raises(OptionError, match=rf"^{owner} has no option 'sead'") as raised:
        _call(entry, sead=1)
    assert raised.value.hint is not None


@pytest.mark.parametrize(
    "build",
    [
        lambda: InferenceOptions(exact_max_atoms=31),
        lambda: LearningOptions(optimizer="adam"),
        lambda: StructureOptions(max_scored=0),
        lambda: StoreOptions(timeout=-1),
        lambda: LearnerConfig(strategy="laplase"),
        lambda: LearnerConfig(structure_threshold=1.5),
        lambda: LearnerConfig(training="batch"),
    ],
)
def test_options_objects_validate_on_construction(build: Callable[[], object]) -> None:
    with pytest.raises(OptionError) as raised:
        build()
    assert SHAPE.match(raised.value.message), raised.value.message


def test_an_options_object_and_keywords_combine(tmp_path: Path) -> None:
    mln, db = parse_mln(MODEL), parse_database("Smokes(A)\n!Smokes(B)\n")
    options = InferenceOptions(method="gibbs", samples=200, seed=1)
    one = infer(mln, [db], query=["Cancer"], options=options, chains=2)
    assert one.diagnostics.method == "gibbs" and one.diagnostics.chains == 2
    with pytest.raises(OptionError, match="options must be a InferenceOptions"):
        infer(mln, [db], query=["Cancer"], options=LearningOptions())  # type: ignore[arg-type]
    with pytest.raises(OptionError, match=r"StoreOptions\.retries must be an integer >= 0"):
        KnowledgeBase.create(tmp_path / "kb", mln, options=StoreOptions(retries=-1))
    with pytest.raises(OptionError, match=r"^LearnerConfig\.prior_mean must be one of"):
        CumulativeLearner.from_mln(mln, LearnerConfig(prior_mean="input"))
