"""Variable elimination against its naive twins: enumeration, brute force, transfer matrices."""

from __future__ import annotations

import itertools
import json
import math
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mlncla.cli import main
from mlncla.errors import HardConstraintError, InferenceError
from mlncla.grounding import find_components, ground
from mlncla.grounding.reference import enumerate_marginals
from mlncla.inference import InferenceOptions, infer
from mlncla.inference.elimination import solve_elimination
from mlncla.inference.exact import solve_exact
from mlncla.inference.ordering import best_plan, plan_elimination
from mlncla.inference.subnetwork import LocalNetwork, select_components
from mlncla.model import MLN, Evidence
from mlncla.options import OptionError
from mlncla.syntax import parse_database, parse_mln
from tests.random_models import ATOMS, model_text

# ---------------------------------------------------------------- random models, blocks


def _blocks(r_block: bool, s_block: bool) -> list[list[str]]:
    blocks = []
    if r_block:
        blocks += [[f"R({a},{b})" for b in "ABC"] for a in "ABC"]
    if s_block:
        blocks += [[f"S({a},{b})" for b in "DE"] for a in "ABC"]
    return blocks


@st.composite
def blocked_case(draw: st.DrawFn, max_unknown: int = 16) -> tuple[str, str]:
    """A random model whose R and/or S are exactly-one blocks, and evidence over every
    atom that keeps each block possible (one member true, or at least one unknown)."""
    model = draw(model_text(allow_hard=True))
    r_block, s_block = draw(st.booleans()), draw(st.booleans())
    if r_block:
        model = model.replace("R(t, t)\n", "R(t, t!)\n", 1)
    if s_block:
        model = model.replace("S(t, u)\n", "S(t, u!)\n", 1)
    marks = dict.fromkeys(ATOMS, "")
    for atom in ATOMS:
        marks[atom] = draw(st.sampled_from(["", "!", "?"]))
    unknown = 0
    for block in _blocks(r_block, s_block):
        true = draw(st.integers(-1, len(block) - 1))
        for j, atom in enumerate(block):
            marks[atom] = "" if j == true else ("!" if true >= 0 else marks[atom] or "?")
        if true < 0 and unknown + len(block) > max_unknown:  # too many: settle it
            marks[block[0]] = ""
            for atom in block[1:]:
                marks[atom] = "!"
        unknown += sum(marks[a] == "?" for a in block)
    members = {a for b in _blocks(r_block, s_block) for a in b}
    for atom in ATOMS:
        if atom not in members and marks[atom] == "?":
            if unknown >= max_unknown:
                marks[atom] = "!"
            unknown += marks[atom] == "?"
    return model, "".join(f"{marks[a]}{a}\n" for a in ATOMS)


def _network(model: str, db: str) -> LocalNetwork | None:
    """The local network of every component (None: the evidence breaks a hard formula)."""
    mln = parse_mln(model)
    evidence = Evidence.from_databases(mln.signature, [parse_database(db)], query=["P", "Q"])
    try:
        network = ground(mln, evidence)
    except HardConstraintError:
        return None
    components = find_components(network)
    chosen = np.arange(components.count)
    return select_components(network, components, chosen, network.mln.weights)


def _score(local: LocalNetwork, world: np.ndarray, component: int) -> float:
    """Log-weight of ``world`` restricted to one component (naive loops)."""
    total = 0.0
    for f in range(local.n_factors):
        if local.factor_component[f] != component:
            continue
        true = True
        for c in range(local.factor_clause_ptr[f], local.factor_clause_ptr[f + 1]):
            literals = range(local.clause_literal_ptr[c], local.clause_literal_ptr[c + 1])
            true &= any(
                bool(world[local.literal_variable[lit]]) == bool(local.literal_positive[lit])
                for lit in literals
            )
        if local.factor_hard[f] and not true:
            return -math.inf
        total += float(local.factor_weight[f]) * true
    for b in range(local.n_blocks):
        members = local.block_variables[local.block_ptr[b] : local.block_ptr[b + 1]]
        if local.block_component[b] == component and world[members].sum() != 1:
            return -math.inf
    return total


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=blocked_case())
def test_elimination_equals_enumeration_on_random_models(case: tuple[str, str]) -> None:
    local = _network(*case)
    if local is None or local.n_variables == 0:
        return
    expected = solve_exact(local)
    found = solve_elimination(local, 1 << 22)
    assert found.solved.all()
    np.testing.assert_array_equal(found.feasible, expected.feasible)
    ok = expected.feasible
    np.testing.assert_allclose(found.log_partition[ok], expected.log_partition[ok], atol=1e-9)
    on = ok[local.component]
    np.testing.assert_allclose(found.marginals[on], expected.marginals[on], rtol=0, atol=1e-9)
    assert np.isnan(found.marginals[~on]).all()
    # max-product: a state as good as enumeration's best, keeping every block
    best = solve_elimination(local, 1 << 22, map_state=True)
    for c in np.flatnonzero(ok):
        chosen = _score(local, best.map_state, int(c))
        assert chosen == pytest.approx(_score(local, expected.map_state, int(c)), abs=1e-9)
        assert chosen == pytest.approx(best.log_partition[c], abs=1e-9)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=blocked_case(max_unknown=7))
def test_infer_by_elimination_matches_brute_force(case: tuple[str, str]) -> None:
    model, db = case
    mln = parse_mln(model)
    query = ["P", "Q", "R", "S"]
    evidence = Evidence.from_databases(mln.signature, [parse_database(db)], query=query)
    try:
        expected = enumerate_marginals(mln, evidence)
    except ValueError:  # the hard formulas and blocks admit no world
        with pytest.raises(HardConstraintError):
            infer(mln, evidence, query=query, method="exact", exact_max_atoms=0)
        return
    result = infer(mln, evidence, query=query, method="exact", exact_max_atoms=0)
    assert result.diagnostics.enumerated_components == 0
    assert result.diagnostics.eliminated_components == result.diagnostics.components
    for name, p in result.marginals().items():
        assert p == pytest.approx(expected[name], abs=1e-9), name


# ---------------------------------------------------------------- chains and grids

CHAIN = """Next(node, node)
Obs(node)
P(node)
0.8 Next(x, y) => (P(x) <=> P(y))
-0.3 P(x)
1.5 Obs(x) => P(x)
"""


def _chain_reference(n: int, observed: np.ndarray) -> np.ndarray:
    """P(P(N_i)) on the chain by forward-backward over 2 x 2 transfer matrices."""
    edge = np.exp(0.8 * np.eye(2))
    unit = np.exp(np.outer(-0.3 + 1.5 * observed, [0, 1]))  # (n, 2)
    forward = np.zeros((n, 2))
    backward = np.ones((n, 2))
    forward[0] = unit[0] / unit[0].sum()
    for i in range(1, n):
        f = (forward[i - 1] @ edge) * unit[i]
        forward[i] = f / f.sum()
    for i in range(n - 2, -1, -1):
        b = edge @ (unit[i + 1] * backward[i + 1])
        backward[i] = b / b.sum()
    joint = forward * backward
    return joint[:, 1] / joint.sum(axis=1)


def _timed(function):  # type: ignore[no-untyped-def]
    function()  # warm-up: imports, numba caches
    started = time.perf_counter()
    result = function()
    return result, time.perf_counter() - started


@pytest.mark.timing
def test_a_1000_atom_chain_is_solved_exactly_by_auto_within_a_second() -> None:
    n = 1000
    observed = (np.random.default_rng(0).random(n) < 0.2).astype(float)
    db = "".join(f"Next(N{i}, N{i + 1})\n" for i in range(n - 1))
    db += "".join(f"Obs(N{i})\n" for i in np.flatnonzero(observed))
    mln = parse_mln(CHAIN)
    evidence = Evidence.from_databases(mln.signature, [parse_database(db)], query=["P"])
    result, seconds = _timed(lambda: infer(mln, evidence, query=["P"]))
    d = result.diagnostics
    assert (d.components, d.eliminated_components, d.sampled_components) == (1, 1, 0)
    assert d.treewidth == 1 and d.largest_table == 4
    assert result.exact.all()
    found = result.marginals()
    reference = _chain_reference(n, observed)
    for i in (0, 1, 17, 500, 998, 999):
        assert found[f"P(N{i})"] == pytest.approx(reference[i], abs=1e-9)
    assert seconds <= 1.0


GRID = """Right(cell, cell)
Down(cell, cell)
Obs(cell)
Forbid(cell)
P(cell)
0.6 Right(a, b) => (P(a) <=> P(b))
-0.9 Down(a, b) => (P(a) <=> P(b))
1.1 Obs(a) => P(a)
-0.4 P(a)
Forbid(a) => !P(a).
"""


def _grid_reference(rows: int, observed: np.ndarray, forbid: np.ndarray) -> np.ndarray:
    """P(P(C_r_c)) on a rows x 3 grid by forward-backward over rows (8 states each)."""
    states = np.array(list(itertools.product((0, 1), repeat=3)))  # bit c = column c
    within = 0.6 * ((states[:, :2] == states[:, 1:]).sum(axis=1))
    down = np.exp(-0.9 * (states[:, None, :] == states[None, :, :]).sum(axis=2))
    unit = np.exp(within[None, :] + (states[None] * (-0.4 + 1.1 * observed[:, None, :])).sum(2))
    unit = unit * ~(states[None] & forbid[:, None, :]).any(axis=2)  # hard: forbidden cells false
    forward, backward = np.zeros((rows, 8)), np.ones((rows, 8))
    forward[0] = unit[0] / unit[0].sum()
    for r in range(1, rows):
        f = (forward[r - 1] @ down) * unit[r]
        forward[r] = f / f.sum()
    for r in range(rows - 2, -1, -1):
        b = down @ (unit[r + 1] * backward[r + 1])
        backward[r] = b / b.sum()
    joint = forward * backward
    joint /= joint.sum(axis=1, keepdims=True)
    return joint @ states  # (rows, 3)


def _grid(rows: int) -> tuple[MLN, Evidence, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(3)
    observed = (rng.random((rows, 3)) < 0.3).astype(float)
    forbid = rng.random((rows, 3)) < 0.1
    lines = []
    for r in range(rows):
        for c in range(3):
            if c < 2:
                lines.append(f"Right(C{r}_{c}, C{r}_{c + 1})")
            if r + 1 < rows:
                lines.append(f"Down(C{r}_{c}, C{r + 1}_{c})")
            if observed[r, c]:
                lines.append(f"Obs(C{r}_{c})")
            if forbid[r, c]:
                lines.append(f"Forbid(C{r}_{c})")
    mln = parse_mln(GRID)
    db = parse_database("\n".join(lines) + "\n")
    closed = ["Right", "Down", "Obs", "Forbid"]  # (even when no cell is observed or forbidden)
    evidence = Evidence.from_databases(mln.signature, [db], query=["P"], closed_world=closed)
    return mln, evidence, observed, forbid


@pytest.mark.timing
def test_a_30_by_3_grid_is_solved_exactly_by_auto_within_a_second() -> None:
    mln, evidence, observed, forbid = _grid(30)
    result, seconds = _timed(lambda: infer(mln, evidence, query=["P"]))
    d = result.diagnostics
    assert (d.components, d.eliminated_components, d.sampled_components) == (1, 1, 0)
    assert d.treewidth == 3 and d.largest_table == 16
    found = result.marginals()
    reference = _grid_reference(30, observed, forbid)
    for r, c in ((0, 0), (0, 2), (7, 1), (15, 0), (29, 2), (29, 1)):
        assert found[f"P(C{r}_{c})"] == pytest.approx(reference[r, c], abs=1e-9), (r, c)
    assert all(found[f"P(C{r}_{c})"] == 0.0 for r, c in zip(*np.nonzero(forbid), strict=True))
    assert seconds <= 1.0


def test_a_component_above_the_budget_is_sampled_and_the_diagnostics_say_so() -> None:
    mln, evidence, _, _ = _grid(8)  # 24 atoms: too many to enumerate
    result = infer(mln, evidence, query=["P"], exact_max_table=8, samples=200, seed=1)
    d = result.diagnostics
    assert (d.eliminated_components, d.sampled_components, d.exact_components) == (0, 1, 0)
    assert d.needed_table == 16 and d.largest_table == 0 and d.treewidth == -1
    assert d.samplers == {"mcsat": 1}  # (it has a hard formula)
    assert d.solvers == (
        "sampling: 1 components, as their elimination needs a table of at least 16 entries "
        "(exact_max_table=8)",
    )
    assert not result.exact.any()
    with pytest.raises(
        InferenceError, match=r"a component has \d+ unknown atoms, too many"
    ) as info:
        infer(mln, evidence, query=["P"], method="exact", exact_max_table=8)
    assert "needs a table of at least 16 entries (exact_max_table=8)" in str(info.value)
    assert "raise exact_max_table" in str(info.value.hint)


def test_why_a_component_is_not_eliminated() -> None:
    n = 40
    mln = parse_mln(CHAIN)
    db = parse_database("".join(f"Next(N{i}, N{i + 1})\n" for i in range(n - 1)))
    evidence = Evidence.from_databases(mln.signature, [db], query=["P"])
    # every table fits 4 entries, but not all of them together in 8 x 4
    result = infer(mln, evidence, query=["P"], exact_max_table=4, samples=100, seed=1)
    (reason,) = result.diagnostics.solvers
    assert reason.startswith("sampling: 1 components, as their elimination needs tables of ")
    assert reason.endswith("entries in all (more than 8 x exact_max_table=4)")
    assert result.diagnostics.needed_table > 32
    off = infer(mln, evidence, query=["P"], exact_max_table=0, samples=100, seed=1)
    assert off.diagnostics.solvers == (
        "sampling: 1 components, as elimination is off (exact_max_table=0)",
    )
    assert off.diagnostics.needed_table == 0
    with pytest.raises(InferenceError, match=r"and elimination is off \(exact_max_table=0\)"):
        infer(mln, evidence, query=["P"], method="exact", exact_max_table=0)


def test_map_by_max_product_on_a_grid() -> None:
    mln, evidence, _, _ = _grid(5)
    result = infer(mln, evidence, query=["P"], method="map", exact_max_atoms=0)
    assert result.diagnostics.eliminated_components == 1
    network = ground(mln, evidence)
    components = find_components(network)
    local = select_components(network, components, np.array([0]), network.mln.weights)
    assert local.n_variables == 15
    expected = solve_exact(local)  # the naive twin: the best of 2^15 worlds
    found = solve_elimination(local, 1 << 22, map_state=True)
    assert _score(local, found.map_state, 0) == pytest.approx(
        _score(local, expected.map_state, 0), abs=1e-12
    )
    assert result.state is not None
    by_atom = dict(zip(result.atoms.tolist(), result.state.tolist(), strict=True))
    world = np.array([by_atom[int(a)] for a in components.variables[local.variables]])
    assert _score(local, world, 0) == pytest.approx(_score(local, found.map_state, 0), abs=1e-12)


# ---------------------------------------------------------------- order, options, CLI


def test_min_fill_order_on_a_star_and_a_cycle() -> None:
    # a block of 4 values joined to 5 atoms: eliminating the atoms first, tables of 8
    star = plan_elimination([4, 2, 2, 2, 2, 2], [(0, v) for v in range(1, 6)], max_table=64)
    assert star.fits and star.largest_table == 8 and 0 not in star.order[:4]
    assert star.treewidth == 1
    cycle = plan_elimination([2] * 6, [(i, (i + 1) % 6) for i in range(5)] + [(0, 5)], 64)
    assert cycle.treewidth == 2 and cycle.largest_table == 8
    assert sorted(cycle.order) == list(range(6))
    # every step's message goes to a later step that eliminates one of its variables
    for step, parent in enumerate(cycle.parent):
        separator = set(cycle.clusters[step]) - {cycle.order[step]}
        if parent >= 0:
            assert parent > step and cycle.order[parent] in separator
        else:
            assert not separator
    clique = plan_elimination([2] * 5, [tuple(range(5))], max_table=16)
    assert not clique.fits and clique.needed == 32 and clique.order == ()


def test_best_plan_sweeps_wide_grids() -> None:
    rows, width = 20, 10
    scopes = [(r * width + c, r * width + c + 1) for r in range(rows) for c in range(width - 1)]
    scopes += [(r * width + c, (r + 1) * width + c) for r in range(rows - 1) for c in range(width)]
    greedy = plan_elimination([2] * (rows * width), scopes, 1 << 22)
    best = best_plan([2] * (rows * width), scopes, 1 << 22)
    assert best.treewidth <= width + 1 < greedy.treewidth
    swept = plan_elimination([2] * (rows * width), scopes, 1 << 22, heuristic="sweep")
    assert (best.largest_table, best.order) == (swept.largest_table, swept.order)
    # within the budget of the sweep only: the other two do not fit
    assert best_plan([2] * (rows * width), scopes, swept.largest_table).fits
    assert not plan_elimination([2] * (rows * width), scopes, swept.largest_table).fits


def test_exact_max_table_is_validated() -> None:
    with pytest.raises(
        OptionError, match=r"exact_max_table must be an integer in 0\.\.\d+, got -1"
    ):
        InferenceOptions(exact_max_table=-1)


def test_infer_json_reports_the_solvers(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "grid.mln").write_text(GRID)
    lines = [f"Right(C{r}_{c}, C{r}_{c + 1})" for r in range(4) for c in range(2)]
    lines += [f"Down(C{r}_{c}, C{r + 1}_{c})" for r in range(3) for c in range(3)]
    (tmp_path / "grid.db").write_text("\n".join(lines) + "\n")
    args = ["infer", str(tmp_path / "grid.mln"), "-e", str(tmp_path / "grid.db"), "-q", "P"]
    assert main([*args, "--format", "json"]) == 0
    d = json.loads(capsys.readouterr().out)["diagnostics"]
    assert (d["exact_components"], d["eliminated_components"], d["enumerated_components"]) == (
        1,
        1,
        0,
    )
    assert (d["treewidth"], d["largest_table"], d["needed_table"]) == (3, 16, 0)
    assert d["solvers"][0].startswith("elimination: 1 components of more than 20 unknown atoms")
    assert main([*args, "--format", "json", "--exact-max-table", "0", "--samples", "100"]) == 0
    d = json.loads(capsys.readouterr().out)["diagnostics"]
    assert (d["exact_components"], d["sampled_components"]) == (0, 1)


@pytest.mark.parametrize("method", ["exact", "auto"])
def test_a_component_without_a_feasible_world_is_an_error_not_a_warning(method: str) -> None:
    # Q(x) <=> x = y for every y: no world satisfies it; the enumeration's running
    # log-sum-exp must not compute -inf - -inf on the way (warnings are errors here).
    mln = parse_mln("t = {A, B, C}\nQ(t)\nP(t)\n(Q(x) <=> x = y).\nP(x).\n")
    db = parse_database("P(A)\nP(B)\nP(C)\n")
    with pytest.raises(HardConstraintError, match="cannot all be true"):
        infer(mln, [db], query=["Q"], method=method)
