"""The missing-observation study: its smoke preset from the CLI, and its pieces against
hand-computed answers."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from mlncla.cli import main
from mlncla.experiments.common import dataset
from mlncla.experiments.missing import (
    PROPERTIES,
    MissingConfig,
    functional_properties,
    hidden_orders,
    masked_evidence,
    with_blocks,
)
from mlncla.inference import infer
from mlncla.options import OptionError
from mlncla.syntax import parse_database, parse_mln

TOY = "colour = {Red, Blue}\nHas(object, colour)\nCan(object, act)\n0 Has(o,+c) => Can(o,+a)\n"


def test_missing_smoke_runs_from_the_cli_and_writes_its_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "missing"
    assert main(["experiment", "missing", "--preset", "smoke", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "missing study, preset smoke" in printed
    assert "mean test ROC AUC" in printed and "mean test CLL per atom" in printed
    for file in ("results.json", "runs.csv", "summary.csv", "cll_summary.csv"):
        assert (out / file).is_file(), file
    for suffix in ("png", "svg"):
        assert (out / f"missing.{suffix}").is_file()
    results = json.loads((out / "results.json").read_text())
    assert results["functional"] == ["HasWeight", "HasSize"]
    rows = results["runs"]
    assert {r["learner"] for r in rows} == {"CL-naive", "batch-discriminative"}
    assert {(r["assumption"], r["hidden"]) for r in rows} == {
        (a, k) for a in ("open", "closed", "functional") for k in (0, 1)
    }
    for row in rows:
        assert 0.0 <= row["auc"] <= 1.0 and row["cll"] < 0.0
    # nothing hidden: the three assumptions are the same question
    for learner in ("CL-naive", "batch-discriminative"):
        seen = [r for r in rows if r["learner"] == learner and r["hidden"] == 0]
        assert len(seen) == 3
        assert all(math.isclose(r["cll"], seen[0]["cll"]) for r in seen)
        assert all(r["exact"] == 1.0 for r in seen)
    # closed world leaves every component without unknown properties: all exact
    assert all(r["exact"] == 1.0 for r in rows if r["assumption"] == "closed")
    # three test objects, each hiding one property at k = 1
    (hidden,) = results["hidden"]
    assert len(hidden) == 3 and all(sorted(o) == sorted(PROPERTIES) for o in hidden.values())
    (out / "missing.png").unlink()
    assert main(["experiment", "plot", str(out)]) == 0
    assert (out / "missing.png").is_file()


def test_only_weight_and_size_are_functional_on_the_affordance_data() -> None:
    assert functional_properties(dataset(), PROPERTIES) == ("HasWeight", "HasSize")


def test_hidden_orders_are_seeded_permutations() -> None:
    objects = [f"O{k}" for k in range(30)]
    first = hidden_orders(objects, PROPERTIES, np.random.default_rng([4, 1]))
    assert first == hidden_orders(objects, PROPERTIES, np.random.default_rng([4, 1]))
    assert all(sorted(order) == sorted(PROPERTIES) for order in first.values())
    # 30 objects drawing one of 4 first properties: all alike has probability 4 * 4^-30
    assert len({order[0] for order in first.values()}) > 1


def test_masked_evidence_per_assumption() -> None:
    mln = parse_mln(TOY)
    db = parse_database("Has(Cup, Red)\nHas(Pot, Blue)\n")
    hidden = {"Cup": ("Has",)}
    opened = masked_evidence(mln.signature, db, hidden, "open", "Can", ("Has",))
    assert opened.counts("Has") == {"true": 1, "false": 1, "unknown": 2}
    assert opened.values[opened.index.atom_id("Has", ("Cup", "Red"))] == -1
    closed = masked_evidence(mln.signature, db, hidden, "closed", "Can", ("Has",))
    assert closed.counts("Has") == {"true": 1, "false": 3, "unknown": 0}
    # every object hiding the predicate: no atom of it is left, and it is still closed
    everything = {"Cup": ("Has",), "Pot": ("Has",)}
    closed = masked_evidence(mln.signature, db, everything, "closed", "Can", ("Has",))
    assert closed.counts("Has") == {"true": 0, "false": 4, "unknown": 0}
    opened = masked_evidence(mln.signature, db, everything, "open", "Can", ("Has",))
    assert opened.counts("Has") == {"true": 0, "false": 0, "unknown": 4}


def test_masked_evidence_refuses_an_unknown_assumption() -> None:
    mln = parse_mln(TOY)
    with pytest.raises(ValueError, match=r"^unknown assumption 'half' \(valid: open, closed"):
        masked_evidence(mln.signature, parse_database("Has(Cup, Red)\n"), {}, "half", "Can")


def _brute_force(weights: dict[str, float], functional: bool) -> float:
    """P(Can(Cup,Go)) with both Has(Cup, c) unknown, by enumerating the worlds."""
    numerator = total = 0.0
    for red, blue, can in itertools.product((0, 1), repeat=3):
        if functional and red + blue != 1:
            continue
        # a formula Has(Cup,c) => Can(Cup,Go) is true unless Has is true and Can false
        has = {"Red": red, "Blue": blue}
        score = sum(w for c, w in weights.items() if not (has[c] and not can))
        total += math.exp(score)
        numerator += math.exp(score) * can
    return numerator / total


@pytest.mark.parametrize("functional", [False, True])
def test_a_hidden_functional_value_is_averaged_over_with_the_model(functional: bool) -> None:
    mln = parse_mln("act = {Go}\n" + TOY)
    weights = {"Red": 1.5, "Blue": -2.0}
    by_colour = [weights[dict(f.binding)["c"]] for f in mln.formulas]
    mln = mln.with_weights(by_colour)
    model = with_blocks(mln, ["Has"]) if functional else mln
    assert model.signature.predicate("Has").block == (1 if functional else None)
    assert model.weights.tolist() == mln.weights.tolist()
    db = parse_database("Has(Cup, Red)\n")
    evidence = masked_evidence(model.signature, db, {"Cup": ("Has",)}, "open", "Can", ("Has",))
    result = infer(model, evidence, query=["Can"], method="exact")
    assert result.probability("Can(Cup,Go)") == pytest.approx(
        _brute_force(weights, functional), rel=1e-12
    )


def test_missing_config_refuses_bad_values() -> None:
    with pytest.raises(OptionError, match=r"^MissingConfig\.hidden must be one or more of: an "):
        MissingConfig(hidden=(5,))
    with pytest.raises(OptionError, match=r"^MissingConfig\.assumptions .* 'open', 'closed'"):
        MissingConfig(assumptions=("half",))
