from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from mlncla.cli import main
from mlncla.experiments import run_experiment
from mlncla.experiments.common import mean_interval
from mlncla.experiments.constants import ConstantsConfig, constants_run
from mlncla.experiments.formulas import FormulasConfig
from mlncla.experiments.runner import run_all
from mlncla.options import OptionError


def _check_schema(results: dict, experiment: str) -> None:  # type: ignore[type-arg]
    for key in ("config", "seed", "mlncla", "timings", "summary", "runs", "dataset"):
        assert key in results, key
    assert results["experiment"] == experiment
    assert "reconstruction" in results["dataset"]
    for row in results["runs"]:
        assert math.isnan(row["auc"]) or 0.0 <= row["auc"] <= 1.0
    for row in results["summary"]:
        assert row["low"] <= row["mean"] <= row["high"]


def _without_times(rows: list[dict]) -> list[dict]:  # type: ignore[type-arg]
    return [{k: v for k, v in row.items() if k != "learn_time"} for row in rows]


def test_constants_smoke_writes_files_and_is_deterministic(tmp_path: Path) -> None:
    results = run_experiment("constants", preset="smoke", out=tmp_path, progress=False)
    _check_schema(results, "constants")
    learners = {r["learner"] for r in results["runs"]}
    assert learners == {
        "CL-naive",
        "CL-conservative",
        "CL-balanced",
        "CL-bayes",
        "CL-laplace",
        "CL-online",
        "batch-discriminative-seen",
        "batch-generative-seen",
    }
    assert {r["step"] for r in results["runs"]} == set(range(1, 9))
    assert len({r["pair"] for r in results["pairs"]}) == 9
    assert 0.0 <= results["baselines"]["discriminative"]["auc"] <= 1.0
    for name in (
        "results.json",
        "summary.csv",
        "runs.csv",
        "fig3a_constants.png",
        "fig3a_constants.svg",
        "fig4_marginals.png",
    ):
        assert (tmp_path / name).is_file(), name
    again = run_experiment("constants", preset="smoke", progress=False)
    assert _without_times(again["runs"]) == _without_times(results["runs"])
    assert again["pairs"] == results["pairs"]
    other_seed = run_experiment("constants", preset="smoke", seed=1, progress=False)
    assert other_seed["orders"] != results["orders"]


def test_formulas_and_marginals_smoke(tmp_path: Path) -> None:
    formulas = run_experiment("formulas", preset="smoke", out=tmp_path / "f", progress=False)
    _check_schema(formulas, "formulas")
    assert formulas["config"]["step_data"] == "known"
    assert sorted(formulas["orders"][0]) == [1, 2, 3, 4, 5]
    assert {r["learner"] for r in formulas["runs"]} >= {"CL-balanced", "batch-discriminative"}
    assert (tmp_path / "f" / "fig3b_formulas.svg").is_file()
    paired = {(r["learner"], r["step"]): r for r in formulas["paired"]}
    assert {r["reference"] for r in formulas["paired"]} == {"CL-naive"}
    assert paired[("CL-balanced", 1)]["n"] == 1 and (tmp_path / "f" / "paired.csv").is_file()
    marginals = run_experiment("marginals", preset="smoke", out=tmp_path / "m", progress=False)
    _check_schema(marginals, "marginals")
    assert all(0.0 <= r["probability"] <= 1.0 for r in marginals["pairs"])
    assert "Camel-Grasp" in {r["pair"] for r in marginals["pair_summary"]}
    assert (tmp_path / "m" / "fig4_marginals.png").is_file()
    crossing = marginals["crossing_summary"]
    assert {r["pair"] for r in crossing} == {r["pair"] for r in marginals["pair_summary"]}
    for name in ("crossing_summary", "volatility_paired", "change_by_step", "pair_volatility"):
        assert (tmp_path / "m" / f"{name}.csv").is_file(), name
    # the paper's strategies train step 1 alike, so they start on the same side of 0.5
    paper = [r for r in crossing if r["learner"] in ("CL-naive", "CL-balanced")]
    sides = {(r["pair"], r["start_side"], r["runs"]) for r in paper}
    assert len(sides) == len({(r["pair"], r["start_side"]) for r in paper})
    assert all(r["same"] + r["later"] + r["earlier"] + r["neither"] == r["runs"] for r in paper)


def test_formulas_step_data_known_tells_strategies_apart_and_new_does_not() -> None:
    from mlncla.experiments.formulas import FormulasConfig, formulas_run

    # run 0 (seed 0): formula order 3-5-4-1-2, 'IsA => IsA' (5) before 'IsA => HasAffordance'
    base = {"runs": 1, "strategies": ("naive", "conservative"), "baselines": False}
    known = formulas_run(FormulasConfig(**base, step_data="known"), 0)
    new = formulas_run(FormulasConfig(**base, step_data="new"), 0)
    assert known["order"] == new["order"] == [3, 5, 4, 1, 2]

    def at(output: dict, learner: str, step: int) -> dict:  # type: ignore[type-arg]
        return next(r for r in output["rows"] if r["learner"] == learner and r["step"] == step)

    # known: every earlier category is retrained on its own predicate, and the strategies
    # reconcile differently
    assert at(known, "CL-naive", 5)["retrained_templates"] == "1+3+4+5"
    assert at(known, "CL-naive", 5)["auc"] != at(known, "CL-conservative", 5)["auc"]
    # new: every strategy gives the same model (0.9801 at step 5, docs/results.md section 2);
    # the only formulas retrained are the 484 of template 5, when template 1 joins their
    # category, and retraining leaves their weights exactly where they were
    for step in range(1, 6):
        assert at(new, "CL-naive", step)["auc"] == at(new, "CL-conservative", step)["auc"]
    assert round(at(new, "CL-naive", 5)["auc"], 4) == 0.9801
    retrained = [r for r in new["rows"] if r["retrained"]]
    found = {(r["step"], r["formula"], r["retrained"], r["retrained_templates"]) for r in retrained}
    assert found == {(4, 1, 484, "5")}
    assert all(r["retrained_max_change"] == 0.0 for r in retrained)


def test_step_data_belongs_to_the_formulas_experiment(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(
        ValueError, match=r"^step_data is an option of the formulas experiment, not 'constants'"
    ):
        run_experiment("constants", preset="smoke", step_data="new", progress=False)
    with pytest.raises(OptionError, match=r"^FormulasConfig.step_data must be one of 'known', "):
        FormulasConfig(step_data="old")
    with pytest.raises(SystemExit):
        main(["experiment", "constants", "--step-data", "new"])
    assert "unrecognized arguments: --step-data new" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["experiment", "formulas", "--step-data", "old"])
    printed = capsys.readouterr().err
    assert re.search(r"invalid choice: 'old' \(choose from '?known'?, '?new'?\)", printed)


def test_cli_prints_the_table_and_replots(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "c"
    assert (
        main(["experiment", "constants", "--preset", "smoke", "--runs", "1", "--out", str(out)])
        == 0
    )
    printed = capsys.readouterr().out
    assert "mean test ROC AUC" in printed and "CL-balanced" in printed
    assert "batch discriminative on all 40 objects" in printed
    assert "paired AUC difference from CL-naive" in printed
    assert "mean |dp| from one step to the next" in printed
    assert "first step across 0.5" in printed and "Camel-Grasp" in printed
    (out / "fig3a_constants.png").unlink()
    assert main(["experiment", "plot", str(out)]) == 0
    assert (out / "fig3a_constants.png").is_file()
    assert json.loads((out / "results.json").read_text())["config"]["runs"] == 1
    assert main(["experiment", "plot", str(tmp_path / "nothing")]) == 1


def test_cli_runs_chosen_strategies_in_chosen_training_modes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "c"
    arguments = ["experiment", "constants", "--preset", "smoke", "--runs", "1", "--out", str(out)]
    strategies = ["--strategies", "naive,laplace", "--training", "default,joint,category"]
    assert main([*arguments, *strategies]) == 0
    results = json.loads((out / "results.json").read_text())
    learners = {r["learner"] for r in results["runs"]} - {
        "batch-discriminative-seen",
        "batch-generative-seen",
    }
    assert learners == {"CL-naive", "CL-naive-joint", "CL-laplace", "CL-laplace-category"}
    capsys.readouterr()
    with pytest.raises(SystemExit):
        main([*arguments, "--training", "jointly"])
    assert "unknown training mode 'jointly' (valid: default, category, joint, online, osl)" in (
        capsys.readouterr().err
    )
    assert main([*arguments, "--strategies", "laplas"]) == 1
    assert "did you mean 'laplace'?" in capsys.readouterr().err


def test_online_runs_only_in_its_own_training_mode() -> None:
    # trained jointly, online (no prior, the trained weight kept) would be naive-joint again
    from mlncla.experiments.common import learner_configs

    config = ConstantsConfig(strategies=("naive", "online"), training=("default", "joint"))
    configs = dict(learner_configs(config, "HasAffordance"))
    assert list(configs) == ["CL-naive", "CL-naive-joint", "CL-online"]
    assert configs["CL-online"].training is None  # its own: online
    online_only = ConstantsConfig(strategies=("online",), training=("joint", "category"))
    assert learner_configs(online_only, "HasAffordance") == []


def test_strategies_all_is_every_built_in_strategy_naive_first() -> None:
    from mlncla.cli.experiment import _strategies
    from mlncla.knowledge import STRATEGIES

    every = _strategies("all")
    assert every[:4] == ("naive", "conservative", "balanced", "bayes")
    assert sorted(every) == sorted(STRATEGIES.names()) and "laplace-full" in every
    assert _strategies("online, naive") == ("online", "naive")


SMALL = ConstantsConfig(
    runs=2, batch_size=20, strategies=("balanced", "bayes"), seen_baseline_runs=0
)


def test_joblib_processes_give_the_same_numbers() -> None:
    serial = run_all(constants_run, SMALL, range(2), jobs=1, progress=False)
    parallel = run_all(constants_run, SMALL, range(2), jobs=2, progress=False)
    assert [_without_times(r["rows"]) for r in serial] == [
        _without_times(r["rows"]) for r in parallel
    ]


def test_local_dask_cluster_gives_the_same_numbers_as_joblib() -> None:
    distributed = pytest.importorskip("distributed")
    serial = run_all(constants_run, SMALL, range(2), jobs=1, progress=False)
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        on_dask = run_all(constants_run, SMALL, range(2), scheduler=client, progress=False)
    assert [_without_times(r["rows"]) for r in on_dask] == [
        _without_times(r["rows"]) for r in serial
    ]


def test_mean_interval() -> None:
    mean, low, high, n = mean_interval([1.0, 2.0, 3.0, float("nan")])
    assert (mean, n) == (2.0, 3)
    assert low == pytest.approx(2.0 - 4.302652729911275 * 1.0 / 3**0.5)
    assert high == pytest.approx(2.0 + 4.302652729911275 / 3**0.5)
    assert mean_interval([])[3] == 0


def test_formulas_experiment_never_trains_a_category_without_its_query_atoms(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # With --step-data new, every order of the five formulas in which 'IsA => IsA' comes
    # after 'IsA => HasAffordance' hands the latter's category a step with IsA atoms only.
    from mlncla.experiments.formulas import FormulasConfig, formulas_run
    from mlncla.knowledge import learner as learner_module

    trained: list[tuple[int, bool]] = []
    original = learner_module._train_categories

    def spy(knowledge, group, databases, config, strategy, training):  # type: ignore[no-untyped-def]
        for index in group:
            category = knowledge.category(index)
            query = [q for q in config.query if q in category.predicates()]
            present = {lit.predicate for db in databases for lit in db.literals}
            trained.append((index, not query or bool(present & set(query))))
        return original(knowledge, group, databases, config, strategy, training)

    monkeypatch.setattr(learner_module, "_train_categories", spy)
    config = FormulasConfig(runs=1, strategies=("balanced",), baselines=False, step_data="new")
    orders = []
    for run in range(4):
        output = formulas_run(config, run)
        orders.append(output["order"])
    assert any(o.index(5) > o.index(1) for o in orders)  # the case occurs
    assert trained and all(ok for _, ok in trained)


def _square(config: int, run: int) -> dict[str, int]:
    return {"run": run, "value": config * run * run}


def test_runs_in_the_background_log_plain_progress_lines(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from mlncla.experiments import runner

    # stderr is no terminal here: no bar; a line at most every LOG_SECONDS
    assert [r["value"] for r in run_all(_square, 2, range(3), description="noise")] == [0, 2, 8]
    assert capsys.readouterr().err == ""  # quicker than LOG_SECONDS: nothing said
    monkeypatch.setattr(runner, "LOG_SECONDS", 0.0)
    run_all(_square, 2, range(3), description="noise")
    lines = capsys.readouterr().err.splitlines()
    assert [line.split(" after ")[0] for line in lines] == [
        f"noise: {k} of 3 runs done" for k in (1, 2, 3)
    ]
    assert lines[0].endswith(" min 0 s")
    run_all(_square, 2, range(3), progress=False)
    assert capsys.readouterr().err == ""
