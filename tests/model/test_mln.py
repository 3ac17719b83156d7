from __future__ import annotations

import numpy as np
import pytest

from mlncla.model import MLN
from mlncla.model.signature import Signature
from mlncla.syntax import format_mln, parse_mln

MODEL = """
category = {Animal, Tool}
affordance = {Ride, Grasp}
IsA(object, category)
HasAffordance(object, affordance)
Smokes(object)
0.5 IsA(o, +c) => HasAffordance(o, +a)
-0.3 HasAffordance(o, a)
Smokes(o).
"""


def test_templates_expand_in_row_major_order_with_bindings() -> None:
    mln = parse_mln(MODEL)
    assert len(mln) == 4 + 1 + 1
    assert [f.binding for f in mln.formulas[:2]] == [
        (("c", "Animal"), ("a", "Ride")),
        (("c", "Animal"), ("a", "Grasp")),
    ]
    assert mln.weights.tolist() == [0.5, 0.5, 0.5, 0.5, -0.3, 0.0]
    assert mln.hard.tolist() == [False] * 5 + [True]


def test_new_constants_expand_into_new_formulas_and_keep_learned_weights() -> None:
    mln = parse_mln(MODEL)
    learned = mln.with_weights(np.arange(len(mln), dtype=float))
    bigger = learned.signature.with_constants({"affordance": ["Lift"]})
    grown = learned.with_signature(bigger)
    assert len(grown) == 6 + 2
    old = {
        (f.template, f.binding): w for f, w in zip(learned.formulas, learned.weights, strict=True)
    }
    for f, w in zip(grown.formulas, grown.weights, strict=True):
        if (f.template, f.binding) in old:
            assert w == old[(f.template, f.binding)]
        else:
            assert dict(f.binding)["a"] == "Lift"
            assert w == 0.5


def _expanded_one_by_one(mln: MLN, signature: Signature) -> MLN:
    """``with_signature``'s twin: every template expanded again, old weights kept."""
    old = {(f.template, f.binding): w for f, w in zip(mln.formulas, mln.weights, strict=True)}
    fresh = MLN.from_templates(signature, mln.templates)
    weights = [
        old.get((f.template, f.binding), w)
        for f, w in zip(fresh.formulas, fresh.weights, strict=True)
    ]
    return (
        fresh.with_weights(weights)
        if mln.weights_given
        else MLN(signature, fresh.templates, fresh.formulas, weights, fresh.hard)
    )


@pytest.mark.parametrize(
    "constants",
    [{"object": ["Cup", "Horse"]}, {"affordance": ["Lift"]}, {"category": ["Toy"]}, {}],
)
def test_new_signature_gives_the_formulas_of_a_fresh_expansion(
    constants: dict[str, list[str]],
) -> None:
    learned = parse_mln(MODEL).with_weights([1.0, 2.0, 3.0, 4.0, 5.0, 0.0])
    for mln in (parse_mln(MODEL), learned):
        bigger = mln.signature.with_constants(constants)
        grown = mln.with_signature(bigger)
        twin = _expanded_one_by_one(mln, bigger)
        assert grown == twin and grown.signature is bigger
        assert grown.plus_variables == (("c", "a"), (), ())
        if not set(constants) - {"object"}:  # only objects: the same formulas
            assert grown.formulas == mln.formulas


def test_a_template_without_formulas_is_expanded_when_its_domain_fills() -> None:
    mln = parse_mln("t = {}\nu = {A}\nP(t)\nQ(u)\n1 P(+x)\n2 Q(y)\n")
    assert len(mln) == 1
    grown = mln.with_signature(mln.signature.with_constants({"t": ["B", "C"]}))
    assert [f.binding for f in grown.formulas] == [(("x", "B"),), (("x", "C"),), ()]
    assert grown.weights.tolist() == [1.0, 1.0, 2.0]


def test_with_weights_validates_and_round_trips_through_text() -> None:
    mln = parse_mln(MODEL)
    with pytest.raises(ValueError, match="expected 6 weights"):
        mln.with_weights([1.0])
    with pytest.raises(ValueError, match="finite"):
        mln.with_weights([np.nan, 0, 0, 0, 0, 0])
    learned = mln.with_weights([1.25, -2e-7, 3.0, 0.5, 4.0, 0.0])
    text = format_mln(learned)
    assert "1.25 IsA(o, Animal) => HasAffordance(o, Ride)" in text
    assert "-2e-07 IsA(o, Animal) => HasAffordance(o, Grasp)" in text
    assert "4.0 HasAffordance(o, a)" in text
    reread = parse_mln(text)
    assert np.array_equal(reread.weights, learned.weights)
    assert [f.formula for f in reread.formulas] == [f.formula for f in learned.formulas]


def test_expanded_printing_keeps_untrained_template_compact() -> None:
    mln = parse_mln(MODEL)
    assert "0.5 IsA(o, +c) => HasAffordance(o, +a)" in format_mln(mln)
    assert format_mln(mln, expand=True).count("=> HasAffordance(o, ") == 4


def test_weights_are_read_only() -> None:
    mln = parse_mln(MODEL)
    with pytest.raises(ValueError):
        mln.weights[0] = 1.0


def test_a_model_unpickled_without_the_derived_slots_finds_them_again() -> None:
    mln = parse_mln(MODEL)
    del mln._plus, mln._shapes  # as pickled by a version without these slots
    assert mln.plus_variables == (("c", "a"), (), ())
    assert mln.skeleton_shapes == ()
    grown = parse_mln(MODEL)
    del grown._plus, grown._shapes
    assert grown.with_signature(grown.signature).plus_variables == mln.plus_variables
