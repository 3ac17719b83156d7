"""OSL as a training mode: mode declarations, pathfinding, the step, determinism."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mlncla.cli import main
from mlncla.errors import ArityError, MlnclaError, MlnSyntaxError, UndeclaredPredicateError
from mlncla.knowledge import CumulativeLearner, KnowledgeList, LearnerConfig
from mlncla.model import MLN, Database, GroundLiteral
from mlncla.model.signature import Signature
from mlncla.structure.clauses import Clause
from mlncla.structure.modes import parse_modes, resolve_modes
from mlncla.syntax import format_formula, parse_mln
from tests.structure.planted import MODEL, PLANTED, sample_world

MODES = ("mode B(+)", "mode R(-, +)", "mode A(+)", "mode C(+)")
BUSY_LOOP = "while True: pass"


def _stream(steps: int, seed: int = 3) -> list[Database]:
    """Worlds of the planted rule, each step's constants new (``P3_s2``)."""
    rng = np.random.default_rng(seed)
    out = []
    for step in range(steps):
        world = sample_world(rng, people=12, items=12)
        out.append(
            Database(
                tuple(
                    GroundLiteral(lit.predicate, tuple(f"{a}_s{step}" for a in lit.args), lit.truth)
                    for lit in world.literals
                )
            )
        )
    return out


def _learner(**options: object) -> CumulativeLearner:
    declarations = parse_mln(MODEL)
    config = LearnerConfig(
        strategy="naive",
        query=("B",),
        training="osl",
        modes=MODES,
        **options,  # type: ignore[arg-type]
    )
    return CumulativeLearner(KnowledgeList(declarations.signature), config)


def _clauses(learner: CumulativeLearner) -> dict[Clause, float]:
    mln = learner.to_mln()
    found = {}
    for formula, weight in zip(mln.formulas, mln.weights, strict=True):
        clause = Clause.from_formula(formula.formula)
        assert clause is not None
        found[clause.canonical()] = float(weight)
    return found


def _weight_of(clauses: dict[Clause, float], clause: Clause) -> float | None:
    """The weight of ``clause`` in the learned MLN: OSL keeps one of ``body => B`` and
    ``body => !B``, the same clause up to the sign of its weight."""
    flipped = Clause(
        tuple(lit.negated() if lit.predicate == "B" else lit for lit in clause.literals)
    ).canonical()
    if clause.canonical() in clauses:
        return clauses[clause.canonical()]
    return -clauses[flipped] if flipped in clauses else None


def test_osl_recovers_a_planted_rule_within_the_stream() -> None:
    learner = _learner()
    planted = Clause.from_formula(parse_mln(MODEL + PLANTED + "\n").templates[0].formula)
    assert planted is not None
    found_at = None
    for step, database in enumerate(_stream(12), start=1):
        report = learner.learn(evidence=database)
        assert report.methods and set(report.methods.values()) == {"osl"}
        if found_at is None and _weight_of(_clauses(learner), planted) is not None:
            found_at = step
    assert found_at is not None and found_at <= 3  # proposed from the first wrong B atoms
    clauses = _clauses(learner)
    weight = _weight_of(clauses, planted)
    assert weight is not None
    rules = [abs(w) for c, w in clauses.items() if len(c) > 1]
    # after 12 steps of 12 people and 12 items: the strongest rule learned, with the
    # planted sign and size (weight 2)
    assert 1.0 < weight < 3.0 and abs(weight) == max(rules)


def _osl_run() -> tuple[list[str], list[float]]:
    learner = _learner()
    for database in _stream(3, seed=5):
        learner.learn(evidence=database)
    mln = learner.to_mln()
    return [format_formula(f.formula) for f in mln.formulas], [float(w) for w in mln.weights]


def test_an_osl_stream_learns_the_same_kb_under_cpu_load() -> None:
    quiet = _osl_run()
    hog = subprocess.Popen([sys.executable, "-c", BUSY_LOOP])
    try:
        loaded = _osl_run()
    finally:
        hog.kill()
        hog.wait()
    assert len(quiet[0]) > 4  # clauses were learned: the same ones, the same weights
    assert quiet[0] == loaded[0]
    assert np.array_equal(quiet[1], loaded[1])


def test_a_step_keeps_the_accumulators_and_retires_clauses_below_the_threshold() -> None:
    learner = _learner(osl_min_weight=0.3)
    reports = [learner.learn(evidence=db) for db in _stream(3)]
    assert any(r.clauses_retired for r in reports)
    kept = {t for c in learner.knowledge.categories for t in c.triplets.values()}
    assert all(t.accumulator is not None for t in kept)
    for report in reports:
        assert not set(report.clauses_retired) & set(
            format_formula(f.formula) for f in learner.to_mln().formulas
        )


def test_mode_parse_errors_name_the_file_line_and_column() -> None:
    with pytest.raises(MlnSyntaxError) as raised:
        parse_modes("mode A(+)\n  mode R(-, *)\n", "robot.modes")
    error = raised.value
    assert isinstance(error, MlnclaError) and isinstance(error, ValueError)
    assert str(error).startswith("robot.modes:2:13: unknown mode marker '*'")
    assert "    mode R(-, *)\n                ^" in str(error)
    with pytest.raises(MlnSyntaxError, match=r"^robot.modes:1:1: expected a mode declaration"):
        parse_modes("A(+)\n", "robot.modes")
    with pytest.raises(MlnSyntaxError, match=r"^robot.modes:1:7: expected '\(' after 'A'"):
        parse_modes("mode A\n", "robot.modes")
    with pytest.raises(MlnSyntaxError, match=r"^robot.modes:1:12: expected '\)' at the end"):
        parse_modes("mode A(+, #", "robot.modes")
    with pytest.raises(
        MlnSyntaxError, match=r"^robot.modes:1:6: expected a predicate name, got '1A'"
    ):
        parse_modes("mode 1A(+)", "robot.modes")
    signature = parse_mln(MODEL).signature
    with pytest.raises(ArityError, match=r"^robot.modes:1:6: the mode of R has 1 markers, "):
        resolve_modes(parse_modes("mode R(+)", "robot.modes"), signature)
    with pytest.raises(UndeclaredPredicateError, match=r"^robot.modes:1:6: predicate 'Q' is not"):
        resolve_modes(parse_modes("mode Q(+)", "robot.modes"), signature)
    with pytest.raises(MlnSyntaxError, match=r"^robot.modes:2:6: a second mode of A"):
        resolve_modes(parse_modes("mode A(+)\nmode A(-)", "robot.modes"), signature)


def test_default_modes_keep_declared_domains_as_constants() -> None:
    signature = parse_mln("c = {Red, Blue}\nColour(o, c)\nLikes(o)").signature
    assert dict(resolve_modes((), signature)) == {"Colour": ("-", "#"), "Likes": ("-",)}


def test_kb_init_reads_a_modes_file_and_reports_its_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = tmp_path / "model.mln"
    model.write_text(MODEL)
    modes = tmp_path / "robot.modes"
    modes.write_text("// planted\nmode B(+)\nmode R(-, +)\n")
    kb = tmp_path / "robot.kb"
    argv = ["kb", "init", str(kb), "--mln", str(model), "--query", "B", "--training", "osl"]
    assert main([*argv, "--modes", str(modes)]) == 0
    capsys.readouterr()
    modes.write_text("mode B(+)\nmode R(-, ?)\n")
    assert main([*argv[:2], str(tmp_path / "other.kb"), *argv[3:], "--modes", str(modes)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"error: {modes}:2:11: unknown mode marker '?'"), err


def test_osl_without_query_predicates_is_refused() -> None:
    declarations = parse_mln(MODEL)
    learner = CumulativeLearner(
        KnowledgeList(declarations.signature), LearnerConfig(training="osl", query=())
    )
    report = learner.learn(evidence=_stream(1)[0])
    assert report.mode == "none"  # without a query predicate there is nothing to predict
    assert isinstance(MLN.from_templates(declarations.signature, []), MLN)


def test_retiring_keeps_the_predicates_unit_clauses() -> None:
    config = LearnerConfig(
        query=("B",), training="osl", modes=MODES, osl_min_weight=100.0
    )  # every trained clause falls below the threshold
    learner = CumulativeLearner(KnowledgeList(Signature()), config)
    learner.learn(mln=parse_mln(MODEL))  # new declarations only: a unit clause per predicate
    units = {format_formula(f.formula) for f in learner.to_mln().formulas}
    assert units == {"A(a1)", "R(a1, a2)", "B(a1)", "C(a1)"}
    report = learner.learn(evidence=_stream(1)[0])
    assert report.clauses_added and set(report.clauses_retired) == set(report.clauses_added)
    assert {format_formula(f.formula) for f in learner.to_mln().formulas} == units
