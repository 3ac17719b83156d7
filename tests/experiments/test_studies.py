"""The studies beyond the paper: smoke presets from the CLI, files, and their pieces."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from mlncla.cli import main
from mlncla.experiments import run_study
from mlncla.experiments.batch_sizes import BatchSizesConfig, step_sizes
from mlncla.experiments.common import dataset
from mlncla.experiments.noise import PREDICATES, NoiseConfig, conditions, flip_atoms, noise_run
from mlncla.experiments.scale import RESAMPLING, ScaleConfig, resample_objects, scale_run
from mlncla.knowledge import CumulativeLearner
from mlncla.options import OptionError
from mlncla.syntax import parse_database

FIGURES = {"batch-sizes": "batch_sizes", "noise": "noise", "scale": "scale"}


@pytest.mark.parametrize("name", ["batch-sizes", "noise", "scale"])
def test_study_smoke_runs_from_the_cli_and_writes_its_files(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / name
    assert main(["experiment", name, "--preset", "smoke", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"{name} study, preset smoke" in printed and "mean test ROC AUC" in printed
    for file in ("results.json", "runs.csv", "summary.csv"):
        assert (out / file).is_file(), file
    for suffix in ("png", "svg"):
        assert (out / f"{FIGURES[name]}.{suffix}").is_file()
    assert "paired AUC difference from CL-" in printed and (out / "paired.csv").is_file()
    results = json.loads((out / "results.json").read_text())
    assert results["experiment"] == name and results["preset"] == "smoke"
    assert results["paired"] and {r["reference"] for r in results["paired"]} == {
        results["runs"][0]["learner"]
    }
    assert all(0.0 <= r["auc"] <= 1.0 for r in results["runs"])
    for row in results["summary"]:
        assert row["low"] <= row["mean"] <= row["high"]
    (out / f"{FIGURES[name]}.png").unlink()
    assert main(["experiment", "plot", str(out)]) == 0
    assert (out / f"{FIGURES[name]}.png").is_file()


def test_batch_sizes_compares_every_size_at_the_same_checkpoints() -> None:
    results = run_study("batch-sizes", preset="smoke", progress=False)
    by_batch: dict[str, list[int]] = {}
    for row in results["runs"]:
        if row["learner"] == "CL-laplace":
            by_batch.setdefault(row["batch"], []).append(row["checkpoint"])
    assert by_batch["10"] == [10, 20, 30, 40]
    assert by_batch["random"] == [5, 10, 15, 20, 25, 30, 35, 40]  # every run, every checkpoint
    for row in results["runs"]:
        assert row["checkpoint"] <= row["objects_seen"]


def test_checkpoints_passed_by_a_step() -> None:
    from mlncla.experiments.batch_sizes import _checkpoints

    assert _checkpoints(3, 4, 5, 40) == []
    assert _checkpoints(4, 13, 5, 40) == [5, 10]
    assert _checkpoints(35, 40, 5, 40) == [40]
    assert _checkpoints(36, 38, 5, 38) == [38]


@pytest.mark.parametrize("size", [1, 3, 10, "random"])
def test_step_sizes_feed_every_object_once(size: int | str) -> None:
    sizes = step_sizes(size, 40, np.random.default_rng(3), (1, 10))
    assert sum(sizes) == 40 and all(1 <= s <= 10 for s in sizes)
    if size != "random":
        assert all(s == size for s in sizes[:-1])


def test_flip_atoms_flips_each_atom_with_probability_p() -> None:
    constants = tuple(f"C{k}" for k in range(50))
    text = "".join(f"Colour(O{o}, C{k})\n" for o in range(40) for k in range(0, 50, 2))
    db = parse_database(text + "Shape(O0, Round)\n")
    flipped = flip_atoms(db, "Colour", constants, 0.2, np.random.default_rng(0))
    before = {lit.args for lit in db.literals if lit.predicate == "Colour"}
    after = {lit.args for lit in flipped.literals if lit.predicate == "Colour"}
    changed = len(before ^ after)
    n = 40 * 50
    # Binomial(n, 0.2): within four standard deviations of its mean
    assert abs(changed - 0.2 * n) <= 4 * (n * 0.2 * 0.8) ** 0.5
    assert [lit for lit in flipped.literals if lit.predicate == "Shape"] == [
        lit for lit in db.literals if lit.predicate == "Shape"
    ]
    assert flip_atoms(db, "Colour", constants, 0.0, np.random.default_rng(0)).literals == (
        tuple(lit for lit in db.literals if lit.predicate != "Colour")
        + tuple(lit for lit in db.literals if lit.predicate == "Colour")
    )


def test_resampled_objects_follow_the_recipe() -> None:
    data = dataset()
    count = 2000
    objects = resample_objects(data, count, seed=4)
    assert len(objects) == count
    weights = [sum(lit.predicate == "HasWeight" for lit in db.literals) for db in objects]
    assert set(weights) == {1}  # one weight bin per object, like the originals
    affordances = sum(lit.predicate == "HasAffordance" for db in objects for lit in db.literals)
    # expected per object: 0.95 of its affordances + 0.02 of the others, averaged over the
    # training objects (each drawn uniformly); within four standard errors of a sum of
    # independent Bernoulli draws (variance at most count * 15 / 4)
    own = np.array(
        [
            sum(lit.predicate == "HasAffordance" for lit in data.train[n].literals)
            for n in data.train
        ]
    )
    expected = count * float(np.mean(0.95 * own + 0.02 * (15 - own)))
    assert abs(affordances - expected) <= 4 * (count * 15 / 4) ** 0.5
    assert set(RESAMPLING) <= {p.name for p in data.mln.signature.predicates}


def test_study_configs_refuse_bad_values() -> None:
    with pytest.raises(OptionError, match=r"^BatchSizesConfig\.sizes must be one or more of: "):
        BatchSizesConfig(sizes=(0,))
    with pytest.raises(OptionError, match=r"^NoiseConfig\.settings .* one of 'test', 'all'"):
        NoiseConfig(settings=("train",))
    with pytest.raises(OptionError, match=r"^ScaleConfig\.sizes must be increasing"):
        ScaleConfig(sizes=(100, 40))
    with pytest.raises(OptionError, match=r"^ScaleConfig\.training .*, got \('jont',\)") as bad:
        ScaleConfig(training=("jont",))
    assert bad.value.hint == "did you mean 'joint'?"


def test_plot_labels_tell_strategies_from_training_modes() -> None:
    from mlncla.experiments.plots import _base, _other_mode

    assert _base("CL-naive-joint") == "CL-naive" and _other_mode("CL-naive-joint")
    assert _base("CL-online") == "CL-online" and not _other_mode("CL-online")
    assert _base("CL-laplace-full-category") == "CL-laplace-full"
    assert not _other_mode("CL-laplace-full") and not _other_mode("CL-naive-mean0")


def test_scale_reaches_every_size_by_steps_of_step_objects_only(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    learned: list[int] = []
    learn = CumulativeLearner.learn

    def spy(self: CumulativeLearner, mln: object = None, evidence: object = None) -> object:
        assert evidence is not None
        learned.append(len({lit.args[0] for lit in evidence.literals}))  # type: ignore[attr-defined]
        return learn(self, mln, evidence)  # type: ignore[arg-type]

    monkeypatch.setattr(CumulativeLearner, "learn", spy)
    config = ScaleConfig(sizes=(10, 25), batch=False, strategies=("naive",))
    rows = scale_run(config, 0)["rows"]
    assert learned == [5] * 5  # 25 objects, every one in a step of 5, no catch-up step
    assert [(r["objects_seen"], r["steps"], r["timed_steps"]) for r in rows] == [
        (10, 2, 1),  # the step reaching the size is traced for memory, not timed
        (25, 5, 2),
    ]
    for row in rows:
        assert 0 < row["step_s"] <= row["step_max_s"] and row["step_peak_mib"] > 0
        assert row["step_cpu_s"] > 0


def test_scale_sizes_must_be_whole_steps() -> None:
    with pytest.raises(OptionError, match=r"multiples of step_objects \(5\), each at least 10"):
        ScaleConfig(sizes=(10, 22))
    with pytest.raises(OptionError, match=r"each at least 10 objects after the previous one"):
        ScaleConfig(sizes=(10, 15))
    with pytest.raises(OptionError, match=r"got \(5,\)"):
        ScaleConfig(sizes=(5,))


def test_noise_flips_categories_and_affordances_too() -> None:
    config = NoiseConfig(levels=(0.0, 0.5), batch_size=20, strategies=("naive",), baselines=False)
    assert conditions(replace(config, predicates=PREDICATES)) == [
        ("HasVisualAttribute", "test", 0.0),
        ("HasVisualAttribute", "test", 0.5),
        ("HasVisualAttribute", "all", 0.5),
        ("IsA", "test", 0.5),
        ("IsA", "all", 0.5),
        ("HasAffordance", "all", 0.5),  # the test evidence holds no affordance
    ]
    rows = noise_run(replace(config, predicates=("IsA", "HasAffordance")), 0)["rows"]
    clean = {r["auc"] for r in rows if r["noise"] == 0.0}
    assert len(clean) == 1  # learned once, shown in every panel
    assert {(r["predicate"], r["setting"]) for r in rows if r["noise"] == 0.0} == {
        (r["predicate"], r["setting"]) for r in rows if r["noise"] > 0
    }
    noisy = {(r["predicate"], r["setting"]): r["auc"] for r in rows if r["noise"] > 0}
    assert all(auc != next(iter(clean)) for auc in noisy.values())  # half the atoms flipped
    with pytest.raises(OptionError, match=r"^NoiseConfig\.predicates .*'HasAffordance'"):
        NoiseConfig(predicates=("HasWeight",))
