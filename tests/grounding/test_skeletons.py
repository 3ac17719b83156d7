"""Skeleton groups: the token-keyed grouping against a twin that groups by the skeleton
formulas themselves."""

from __future__ import annotations

import re

from hypothesis import given, settings
from hypothesis import strategies as st

from mlncla.grounding.skeletons import MIN_COVERAGE, SkeletonGroup, _skeleton, skeleton_groups
from mlncla.model import MLN
from mlncla.model.signature import PredicateDecl, Signature
from mlncla.syntax import parse_mln
from tests.random_models import HEADER, _well_typed, formula_text


def naive_skeleton_groups(mln: MLN, signature: Signature) -> list[SkeletonGroup]:
    """The groups, keyed by the skeleton formula, its slots, hardness and domains."""
    found: dict[tuple[object, ...], list[tuple[int, tuple[str, ...]]]] = {}
    shapes = {}
    for index, template in enumerate(mln.templates):
        if template.plus_variables:
            continue
        try:
            skeleton, slots, constants = _skeleton(template.formula, signature)
        except (LookupError, TypeError):
            continue
        if not slots:
            continue
        key = (skeleton, slots, template.hard, template.variable_domains)
        found.setdefault(key, []).append((index, constants))
        shapes[key] = (skeleton, slots)
    groups = []
    for key, listed in found.items():
        skeleton, slots = shapes[key]
        members, seen = [], set()
        for index, constants in listed:  # a repeated formula is grounded on its own
            if constants not in seen:
                seen.add(constants)
                members.append((index, constants))
        product = 1
        for _, domain in slots:
            product *= len(signature.domain(domain))
        if len(members) >= 2 and len(members) >= MIN_COVERAGE * product:
            groups.append(
                SkeletonGroup(
                    skeleton, slots, tuple(i for i, _ in members), tuple(c for _, c in members)
                )
            )
    return groups


def _fields(groups: list[SkeletonGroup]) -> list[tuple[object, ...]]:
    return [(g.skeleton, g.slots, g.templates, g.constants) for g in groups]


@st.composite
def _model_of_variants(draw: st.DrawFn) -> str:
    """Formulas and copies of them with other constants (some repeated, some hard)."""
    lines = [HEADER]
    for _ in range(draw(st.integers(1, 3))):
        text = draw(formula_text().filter(_well_typed))
        hard = draw(st.booleans())
        for _ in range(draw(st.integers(1, 6))):
            names = {"A": draw(st.sampled_from("ABC")), "B": draw(st.sampled_from("ABC"))}
            names["C"] = draw(st.sampled_from("ABC"))
            names["D"] = draw(st.sampled_from("DE"))
            variant = re.sub(r"\b[A-D]\b", lambda m, names=names: names[m.group()], text)
            hard_variant = hard and draw(st.booleans())
            lines.append(f"{variant}." if hard_variant else f"1 {variant}")
    return "\n".join(lines) + "\n"


@settings(max_examples=80, deadline=None)
@given(model=_model_of_variants())
def test_groups_equal_grouping_by_the_skeleton_formulas(model: str) -> None:
    mln = parse_mln(model)
    expected = _fields(naive_skeleton_groups(mln, mln.signature))
    assert _fields(skeleton_groups(mln, mln.signature)) == expected  # the model's shapes
    # declarations other than the model's: the shapes are found again, against them
    other = mln.signature.with_predicate(PredicateDecl("Z", ("t",)))
    assert _fields(skeleton_groups(mln, other)) == expected
    bigger = mln.signature.with_constants({"t": ["F", "G", "H"]})  # coverage falls
    assert _fields(skeleton_groups(mln.with_signature(bigger), bigger)) == _fields(
        naive_skeleton_groups(mln.with_signature(bigger), bigger)
    )


def test_constants_in_two_domains_are_two_slots_and_equalities_are_left_alone() -> None:
    text = (
        "t = {A, B}\nu = {A, C}\nP(t)\nS(t, u)\n"
        "1 S(A, A) v P(x)\n1 S(B, A) v P(x)\n1 S(A, C) v P(x)\n1 S(B, C) v P(x)\n"
        "1 P(x) v x = y v S(y, A)\n1 P(x) v x = y v S(y, C)\n"
    )
    mln = parse_mln(text)
    groups = skeleton_groups(mln, mln.signature)
    assert _fields(groups) == _fields(naive_skeleton_groups(mln, mln.signature))
    assert [g.slots for g in groups] == [(("$0", "t"), ("$1", "u")), (("$0", "u"),)]
    assert groups[0].constants == (("A", "A"), ("B", "A"), ("A", "C"), ("B", "C"))
