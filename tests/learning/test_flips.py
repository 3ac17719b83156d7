"""The streamed PLL flip deltas (mlncla.learning.flips) against the in-memory network twin:
the same Delta, objective, gradient and learned weights; limits and errors."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mlncla.errors import GroundingLimitError, HardConstraintError, MlnclaError
from mlncla.learning import learn_weights
from mlncla.learning.data import training_worlds
from mlncla.learning.flips import streamed_flips, streamed_work
from mlncla.learning.flips_reference import flip_pieces, reference_flips
from mlncla.learning.pll import PseudoLikelihood
from mlncla.model import Evidence
from mlncla.model.mln import MLN
from mlncla.syntax import parse_database, parse_mln
from tests.random_models import model_text

SETTINGS = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# Literals of one predicate and sign that can ground to one atom (with constants too),
# three variables, multi-clause formulas, equalities, a hard formula and '+' templates.
RELATIONAL = """\
t = {A, B, C}
c = {X, Y}
P(t)
Q(t, c)
R(t, t)
1 R(x, y) ^ R(x, z) => P(y) v P(z) v x = z
0.5 R(x, y) ^ R(y, z) => R(x, z)
-1 R(x, A) ^ R(x, y) ^ R(y, x) => P(x)
2 P(x) <=> (Q(x, X) v R(x, x))
1 Q(x, +k) ^ R(x, y) => Q(y, +k)
0.3 !P(x) v !P(y) v !R(x, y) v !R(y, x)
R(x, y) => R(y, x).
"""
# The same with the symmetry soft, and a hard formula random worlds often satisfy (its
# atoms are pinned where a flip would break it).
PINNING = RELATIONAL.replace("R(x, y) => R(y, x).", "1.2 R(x, y) => R(y, x)\nQ(x, X) => P(x).")
# Formulas that differ only in their constants are grounded as one skeleton (slots as
# variables; a combination of slots that is no formula is dropped).
SKELETONS = """\
t = {A, B, C}
c = {X, Y, Z}
P(t)
Q(t, c)
R(t, t)
1 Q(x, X) => Q(x, Y)
-0.5 Q(x, Y) => Q(x, Z)
2 Q(x, Z) => Q(x, X)
0.3 Q(x, X) => Q(x, Z)
-1 Q(x, Y) => Q(x, X)
0.7 R(x, A) => P(x)
-1 R(x, B) => P(x)
1.5 R(y, C) ^ Q(y, X) => P(y)
"""
BLOCKS = """\
t = {A, B, C}
s = {L, M, N}
Shape(t, s!)
Near(t, t)
Big(t)
1 Shape(x, +v) ^ Near(x, y) => Big(y)
1 Near(x, y) ^ Near(y, z) => Near(x, z)
0.5 Shape(x, L) => Big(x)
"""


def _random_world(mln: MLN, seed: int) -> Evidence:
    rng = np.random.default_rng(seed)
    lines = []
    for decl in mln.signature.predicates:
        pools = [mln.signature.domain(d).constants or ("A", "B") for d in decl.domains]
        if decl.block is not None:  # one true value per block
            others = [p for i, p in enumerate(pools) if i != decl.block]
            for args in itertools.product(*others):
                chosen = list(args)
                chosen.insert(decl.block, str(rng.choice(pools[decl.block])))
                lines.append(f"{decl.name}({', '.join(chosen)})")
            continue
        for args in itertools.product(*pools):
            if rng.random() < rng.choice([0.2, 0.5, 0.8]):
                lines.append(f"{decl.name}({', '.join(args)})")
    return training_worlds(mln, [parse_database("\n".join(lines) + "\n")])[0]


def _table(pieces) -> dict[tuple[int, int], float]:  # type: ignore[no-untyped-def]
    table: dict[tuple[int, int], float] = {}
    for atoms, formulas, deltas in pieces:
        for a, f, d in zip(atoms.tolist(), formulas.tolist(), deltas.tolist(), strict=True):
            table[(a, f)] = table.get((a, f), 0.0) + d
    return {k: v for k, v in table.items() if v != 0.0}


compared: list[bool] = []  # per world compared entry by entry: whether atoms were pinned


def _compare(model: str, seed: int, chunk_literals: int) -> None:
    mln = parse_mln(model)
    world = _random_world(mln, seed)
    mln = mln.with_signature(world.signature)
    try:
        expected = reference_flips(mln, world)
    except HardConstraintError as error:
        with pytest.raises(HardConstraintError) as raised:
            streamed_flips(mln, world, max_literals=10**9, chunk_literals=chunk_literals)
        hard = [t.span for t in mln.templates if t.hard]
        assert raised.value.span in hard
        if len(hard) == 1:  # several may be violated: each path names the first it finds
            assert raised.value.span == error.span
            assert raised.value.message.split("'")[1] == error.message.split("'")[1]
        return
    pieces, pinned = streamed_flips(mln, world, max_literals=10**9, chunk_literals=chunk_literals)
    compared.append(bool(pinned.any()))
    assert _table(pieces) == _table([expected[:3]])
    np.testing.assert_array_equal(pinned, expected[3])
    piecewise, pinned_piecewise = flip_pieces(mln, world)
    assert _table(piecewise) == _table(pieces)
    np.testing.assert_array_equal(pinned_piecewise, pinned)


@SETTINGS
@given(
    model=model_text(allow_hard=True),
    seed=st.integers(0, 2**16),
    chunk_literals=st.sampled_from([1, 7, 4_000_000]),
)
def test_streamed_flip_deltas_equal_the_network_twin(
    model: str, seed: int, chunk_literals: int
) -> None:
    _compare(model, seed, chunk_literals)


@pytest.mark.parametrize("model", [RELATIONAL, PINNING, BLOCKS, SKELETONS])
@pytest.mark.parametrize("chunk_literals", [1, 7, 4_000_000])
def test_streamed_flip_deltas_equal_the_twin_on_relational_models(
    model: str, chunk_literals: int
) -> None:
    compared.clear()
    for seed in range(8):
        _compare(model, seed, chunk_literals)
    if model is PINNING:  # the worlds did test entries, and pinned atoms
        assert any(compared)
    elif model is not RELATIONAL:
        assert len(compared) == 8


@pytest.mark.parametrize("model", [RELATIONAL, BLOCKS, SKELETONS])
@pytest.mark.parametrize("weighting", ["predicate", "none"])
def test_objective_gradient_and_hessian_equal_the_twin(model: str, weighting: str) -> None:
    mln = parse_mln(model.replace("R(x, y) => R(y, x).", "1 R(x, y) => R(y, x)"))
    worlds = [_random_world(mln, seed) for seed in (3, 4)]
    mln = mln.with_signature(worlds[0].signature)
    streamed, network = (
        PseudoLikelihood.from_worlds(mln, worlds, weighting=weighting, flips=flips)
        for flips in ("streamed", "network")
    )
    w = np.random.default_rng(0).normal(0, 1.5, len(mln))
    v = np.random.default_rng(1).normal(size=len(mln))
    value, gradient = streamed.value_and_gradient(w)
    twin_value, twin_gradient = network.value_and_gradient(w)
    assert value == pytest.approx(twin_value, abs=1e-9)
    np.testing.assert_allclose(gradient, twin_gradient, rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        streamed.hessian_vector(w, v), network.hessian_vector(w, v), rtol=0, atol=1e-9
    )
    assert (streamed.group_starts is None) == (network.group_starts is None)


@pytest.mark.parametrize("model", [RELATIONAL.replace("R(x, y) => R(y, x).", ""), BLOCKS])
def test_learned_weights_equal_the_twin(model: str) -> None:
    mln = parse_mln(model)
    world = _random_world(mln, 11)
    text = "\n".join(
        f"{'!' if world.values[a] == 0 else ''}{world.index.format_atom(a)}"
        for a in range(world.index.size)
    )
    database = parse_database(text + "\n")
    learned = [
        learn_weights(mln, [database], method="generative", pll_flips=flips).mln.weights
        for flips in ("streamed", "network")
    ]
    np.testing.assert_allclose(learned[0], learned[1], rtol=0, atol=1e-9)
    assert np.all(np.isfinite(learned[0]))


# A transitive clause over 600 people: 216 million bindings (648 million literals), the
# network path refuses it, but with 900 true Knows atoms only the bindings that touch one
# of them can change by a flip.
PEOPLE = 600


def _sparse_relation() -> tuple[MLN, Evidence]:
    people = ", ".join(f"P{i}" for i in range(PEOPLE))
    mln = parse_mln(f"p = {{{people}}}\nKnows(p, p)\n1 Knows(x, y) ^ Knows(y, z) => Knows(x, z)\n")
    rng = np.random.default_rng(0)
    pairs = {(int(a), int(b)) for a, b in rng.integers(0, PEOPLE, size=(900, 2))}
    database = parse_database("".join(f"Knows(P{a}, P{b})\n" for a, b in sorted(pairs)))
    world = training_worlds(mln, [database])[0]
    return mln.with_signature(world.signature), world


def test_the_streamed_path_evaluates_only_groundings_a_flip_can_change() -> None:
    mln, world = _sparse_relation()
    with pytest.raises(GroundingLimitError, match="above the limit"):
        flip_pieces(mln, world)
    work = streamed_work(mln, world)
    assert work < 10_000_000  # against 648 million literals for every binding
    pll = PseudoLikelihood.from_worlds(mln, [world], weighting="none")
    # every Knows atom's flip changes the count of the groundings it closes or opens
    assert pll.delta.shape == (PEOPLE * PEOPLE, 1)
    value, gradient = pll.value_and_gradient(np.zeros(1))
    assert value == pytest.approx(-PEOPLE * PEOPLE * np.log(2.0), rel=1e-12)
    assert np.isfinite(gradient).all()


def test_a_request_above_the_limit_is_refused_with_the_limit_and_the_option() -> None:
    mln, world = _sparse_relation()
    with pytest.raises(GroundingLimitError) as raised:
        PseudoLikelihood.from_worlds(mln, [world], max_literals=1000)
    message = str(raised.value)
    assert "generative learning would evaluate about" in message
    assert "above the limit of 1,000" in message
    assert "formula template 1" in message
    assert "max_ground_literals" in message and "--max-ground-literals" in message


def test_unknown_flips_lists_the_valid_ones() -> None:
    mln, world = _sparse_relation()
    with pytest.raises(MlnclaError, match="unknown PLL flips 'memory' \\(valid: streamed, network"):
        PseudoLikelihood.from_worlds(mln, [world], flips="memory")


def test_a_violated_hard_formula_is_named_by_the_streamed_path() -> None:
    mln = parse_mln("t = {A, B}\nR(t, t)\nR(x, y) => R(y, x).\n")
    world = training_worlds(mln, [parse_database("R(A, B)\n")])[0]
    mln = mln.with_signature(world.signature)
    with pytest.raises(HardConstraintError, match="violates the hard formula 'R\\(x, y\\) =>"):
        streamed_flips(mln, world, max_literals=10**6, chunk_literals=100)


@pytest.mark.parametrize("model", [RELATIONAL.replace("R(x, y) => R(y, x).", ""), BLOCKS])
def test_merged_rows_give_the_same_objective(model: str) -> None:
    mln = parse_mln(model)
    worlds = [_random_world(mln, seed) for seed in (5, 6)]
    mln = mln.with_signature(worlds[0].signature)
    pll = PseudoLikelihood.from_worlds(mln, worlds)
    merged = pll.merged()
    if pll.group_starts is not None:  # blocks: rows are grouped, left as they are
        assert merged is pll
        return
    assert merged.delta.shape[0] < pll.delta.shape[0]
    assert merged.atom_weight.sum() == pytest.approx(pll.atom_weight.sum(), rel=1e-12)
    w = np.random.default_rng(2).normal(0, 1.5, len(mln))
    v = np.random.default_rng(3).normal(size=len(mln))
    value, gradient = merged.value_and_gradient(w)
    twin_value, twin_gradient = pll.value_and_gradient(w)
    assert value == pytest.approx(twin_value, abs=1e-9)
    np.testing.assert_allclose(gradient, twin_gradient, rtol=0, atol=1e-9)
    np.testing.assert_allclose(merged.hessian_vector(w, v), pll.hessian_vector(w, v), atol=1e-9)
    np.testing.assert_allclose(merged.hessian_matrix(w), pll.hessian_matrix(w), atol=1e-9)
    np.testing.assert_allclose(merged.hessian_diagonal(w), pll.hessian_diagonal(w), atol=1e-9)


def test_an_existential_over_many_constants_is_not_split_into_its_subsets() -> None:
    # EXIST y R(x, y) expands to one clause of 30 R literals with 30 different constants:
    # no two can be one atom, so only single literals are patterns (not 2^30 subsets)
    constants = ", ".join(f"C{i}" for i in range(30))
    model = f"t = {{{constants}}}\nP(t)\nR(t, t)\n1 P(x) => EXIST y R(x, y)\n0.5 R(x, y) => P(x)\n"
    _compare(model, seed=7, chunk_literals=4_000_000)


@pytest.mark.parametrize("columns", [5, 10**6])  # one integer key per row, or row-wise
def test_merge_rows_equals_a_dictionary_of_rows(columns: int) -> None:
    from scipy.sparse import csr_matrix

    from mlncla.learning.pll import _merge_rows

    rng = np.random.default_rng(0)

    def pattern(k: int) -> list[tuple[int, float]]:
        return sorted(
            {int(c): float(rng.integers(-3, 4) or 1) for c in rng.integers(0, columns, k)}.items()
        )

    patterns = [pattern(int(k)) for k in rng.integers(0, 5, 12)]
    chosen = rng.integers(0, len(patterns), 200)
    rows = [dict(patterns[i]) for i in chosen]
    rows = [{c: float(rng.integers(-3, 4) or 1) for c in r} if i % 7 == 0 else r
            for i, r in enumerate(rows)]  # fmt: skip
    weight = rng.random(len(rows))
    entries = [(r, c, v) for r, row in enumerate(rows) for c, v in row.items()]
    delta = csr_matrix(
        ([e[2] for e in entries], ([e[0] for e in entries], [e[1] for e in entries])),
        shape=(len(rows), columns),
    )
    merged, merged_weight = _merge_rows(delta, weight)
    expected: dict[tuple[tuple[int, float], ...], float] = {}
    for row, w in zip(rows, weight, strict=True):
        key = tuple(sorted(row.items()))
        expected[key] = expected.get(key, 0.0) + w
    found = {}
    for r in range(merged.shape[0]):
        start, stop = merged.indptr[r], merged.indptr[r + 1]
        columns_of, values_of = merged.indices[start:stop], merged.data[start:stop]
        key = tuple(zip(columns_of.tolist(), values_of.tolist(), strict=True))
        assert key not in found
        found[key] = merged_weight[r]
    assert found.keys() == expected.keys()
    for key, w in expected.items():
        assert found[key] == pytest.approx(w, rel=1e-12)


def test_the_streaming_options_are_validated() -> None:
    from mlncla.learning.options import LearningOptions
    from mlncla.options import OptionError

    with pytest.raises(OptionError, match=r"LearningOptions\.pll_flips must be one of 'streamed'"):
        LearningOptions(pll_flips="memory")
    with pytest.raises(
        OptionError, match=r"LearningOptions\.max_ground_literals must be an integer >= 1, got 0"
    ):
        LearningOptions(max_ground_literals=0)
    with pytest.raises(OptionError, match=r"LearningOptions\.chunk_literals must be an integer"):
        LearningOptions(chunk_literals=-5)
    keywords = LearningOptions(max_ground_literals=9, chunk_literals=3).pll_keywords
    assert keywords == {
        "weighting": "predicate",
        "flips": "streamed",
        "max_literals": 9,
        "chunk_literals": 3,
    }


def test_a_small_uw_cse_shaped_dataset_learns_the_same_weights_both_ways(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import importlib.util
    import sys
    from pathlib import Path

    path = Path(__file__).parents[2] / "benchmarks" / "relational_data.py"
    spec = importlib.util.spec_from_file_location("relational_data", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, module)  # its dataclasses look it up
    spec.loader.exec_module(module)
    shape = module.Shape(professors=3, students=8, courses=3, titles=8, projects=2, quarters=2,
                         years=2, areas=2)  # fmt: skip
    model, evidence = module.relational_dataset(shape)
    mln, database = parse_mln(model), parse_database(evidence)
    learned = [
        learn_weights(mln, [database], method="generative", pll_flips=flips).mln.weights
        for flips in ("streamed", "network")
    ]
    np.testing.assert_allclose(learned[0], learned[1], rtol=0, atol=1e-9)
    assert len(learned[0]) == 41 and np.all(np.isfinite(learned[0]))
