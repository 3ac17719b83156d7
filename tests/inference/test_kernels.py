"""The kernels' Python versions against the compiled kernels, and the change-over between them."""

from __future__ import annotations

import logging
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from mlncla.errors import InferenceError
from mlncla.inference import kernel_build, kernels
from mlncla.inference.algorithms import LocalSolution, SamplerOptions
from mlncla.inference.samplers import gibbs, maxwalksat_map, mcsat
from mlncla.inference.subnetwork import LocalNetwork
from mlncla.inference.tempering import tempered_gibbs, tempered_mcsat
from tests.inference.test_twins import HARD, _local, _local_of

ENTRIES = [
    kernels.random_world,
    kernels.recount,
    kernels.reset_requirements,
    kernels.walksat,
    kernels.maxwalksat,
    kernels.mcsat_iterations,
    kernels.gibbs_sweeps,
]

Driver = Callable[[LocalNetwork, SamplerOptions], LocalSolution]
FEW = SamplerOptions(samples=60, burn_in=10, seed=11, chains=2)
FROM_MAP = SamplerOptions(samples=60, seed=4, gibbs_sweep=False, start_map=True)
TEMPERED = SamplerOptions(samples=12, burn_in=6, seed=11, chains=2, walk_steps=10)
DRIVERS: list[tuple[str, Driver, SamplerOptions]] = [
    ("mcsat", mcsat, FEW),
    (
        "mcsat-map-start",
        mcsat,
        SamplerOptions(samples=60, seed=4, gibbs_sweep=False, start_map=True),
    ),
    ("gibbs", gibbs, FEW),
    ("map", maxwalksat_map, SamplerOptions(seed=2, max_flips=300)),
    ("tempered-gibbs", tempered_gibbs, TEMPERED),
    ("tempered-mcsat", tempered_mcsat, TEMPERED),
]


class _FakeBuild:
    """A build that is running for ``calls`` questions, then over; records starts."""

    def __init__(self, calls: int, started: bool = True) -> None:
        self.started = started
        self.calls = calls
        self.starts = 0
        self.waited = False

    def start(self) -> None:
        self.started = True
        self.starts += 1

    def finished(self) -> bool:
        self.calls -= 1
        return self.calls < 0

    def wait(self) -> None:
        self.waited = True
        self.calls = 0


@pytest.fixture
def fresh_kernels(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every entry point as in a new process (its first call decides again)."""
    for entry in ENTRIES:
        monkeypatch.setattr(entry, "_ready", False)
    monkeypatch.setattr(kernels, "_outlook", kernels._Outlook())


def _solve(driver: Driver, local: LocalNetwork, options: SamplerOptions) -> LocalSolution:
    return driver(local, options)


def _assert_same(one: LocalSolution, other: LocalSolution) -> None:
    np.testing.assert_array_equal(one.marginals, other.marginals)
    np.testing.assert_array_equal(one.state, other.state)
    if one.log_odds is not None:
        np.testing.assert_array_equal(one.log_odds, other.log_odds)
    if one.chain is not None:
        assert other.chain is not None
        np.testing.assert_array_equal(one.chain, other.chain)
    assert one.moves == other.moves and one.failures == other.failures


@pytest.mark.parametrize("model", ["smokers", "hard"])
@pytest.mark.parametrize(("name", "driver", "options"), DRIVERS, ids=[d[0] for d in DRIVERS])
def test_python_versions_give_the_compiled_answer(
    monkeypatch: pytest.MonkeyPatch,
    fresh_kernels: None,
    model: str,
    name: str,
    driver: Driver,
    options: SamplerOptions,
) -> None:
    local = _local() if model == "smokers" else _local_of(HARD, "", ["A", "B", "C"])
    monkeypatch.setenv("MLNCLA_KERNELS", "compile")
    compiled = _solve(driver, local, options)
    assert any(entry.compiled for entry in ENTRIES)
    for entry in ENTRIES:
        monkeypatch.setattr(entry, "_ready", False)
    monkeypatch.setenv("MLNCLA_KERNELS", "python")
    python = _solve(driver, local, options)
    assert not any(entry.compiled for entry in ENTRIES)
    _assert_same(python, compiled)


@pytest.mark.parametrize("calls", [0, 1, 3, 6])
def test_a_run_changing_over_to_the_compiled_code_gives_the_same_answer(
    monkeypatch: pytest.MonkeyPatch, fresh_kernels: None, calls: int
) -> None:
    # the build is over after ``calls`` questions: the batches before run in Python
    local = _local()
    options = SamplerOptions(samples=300, burn_in=70, seed=5, chains=2)
    monkeypatch.setenv("MLNCLA_KERNELS", "compile")
    compiled = mcsat(local, options)
    for entry in ENTRIES:
        monkeypatch.setattr(entry, "_ready", False)
    monkeypatch.setenv("MLNCLA_KERNELS", "auto")
    build = _FakeBuild(calls)
    monkeypatch.setattr(kernels, "_build", build)
    python_calls = []
    in_python = kernels.Kernel._python_while_allowed

    def counted(self: kernels.Kernel, args: tuple[object, ...]) -> object:
        python_calls.append(self)
        return in_python(self, args)

    monkeypatch.setattr(kernels.Kernel, "_python_while_allowed", counted)
    changed = mcsat(local, options)
    assert len(python_calls) == calls
    assert kernels.mcsat_iterations.compiled
    _assert_same(changed, compiled)


@pytest.mark.parametrize("budget", [0.0, 1e-4])
def test_past_its_budget_of_python_a_run_waits_for_the_build_and_gives_the_same_answer(
    monkeypatch: pytest.MonkeyPatch, fresh_kernels: None, budget: float
) -> None:
    local = _local()
    options = SamplerOptions(samples=300, burn_in=70, seed=8, chains=2)
    monkeypatch.setenv("MLNCLA_KERNELS", "compile")
    compiled = mcsat(local, options)
    for entry in ENTRIES:
        monkeypatch.setattr(entry, "_ready", False)
    monkeypatch.setenv("MLNCLA_KERNELS", "auto")
    monkeypatch.setattr(kernels, "PYTHON_BUDGET_SECONDS", budget)
    build = _FakeBuild(10**6)
    monkeypatch.setattr(kernels, "_build", build)
    waited = mcsat(local, options)
    assert build.waited
    assert kernels._outlook.spent > 0.0  # the first call ran in Python, within the budget
    assert kernels.mcsat_iterations.compiled
    _assert_same(waited, compiled)


@pytest.mark.parametrize(("max_flips", "python"), [(200, True), (50_000, False)])
def test_a_long_maxwalksat_call_waits_for_the_build(
    monkeypatch: pytest.MonkeyPatch, fresh_kernels: None, max_flips: int, python: bool
) -> None:
    # one MaxWalkSAT call is not interrupted: past MAX_PYTHON_FLIPS it waits from the start
    local = _local_of(HARD, "", ["A", "B", "C"])
    options = SamplerOptions(seed=3, max_flips=max_flips, tries=1)
    monkeypatch.setenv("MLNCLA_KERNELS", "compile")
    compiled = maxwalksat_map(local, options)
    monkeypatch.setattr(kernels.maxwalksat, "_ready", False)
    monkeypatch.setenv("MLNCLA_KERNELS", "auto")
    build = _FakeBuild(10**6)
    monkeypatch.setattr(kernels, "_build", build)
    waited = maxwalksat_map(local, options)
    assert build.waited is not python
    assert (kernels._outlook.spent > 0.0) is python
    _assert_same(waited, compiled)


def test_the_projection_counts_the_rest_of_the_run(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(kernels, "PYTHON_BUDGET_SECONDS", 3.0)
    outlook = kernels._Outlook()
    outlook.before_run = 0.5  # in earlier runs
    outlook.spent = 1.5  # 1 s for the first tenth of this run: 10 s projected
    outlook.done, outlook.total = 10, 100
    assert not outlook.allows_python()
    assert outlook.allows_python(80)  # 90 rows done: 1.1 s projected, 1.6 s in all
    outlook.total = 0  # a run that does not tell: the budget is the process's
    assert outlook.allows_python()
    outlook.spent = 3.5
    assert not outlook.allows_python()
    monkeypatch.setattr(kernels, "_outlook", kernels._Outlook())
    kernels._outlook.spent = 2.0
    kernels.note_progress(0, 100)  # a new run: what was spent is history
    assert kernels._outlook.before_run == kernels._outlook.spent


@pytest.mark.parametrize("allowed", [4, 12])
def test_a_batch_changes_over_mid_way_past_the_budget(
    monkeypatch: pytest.MonkeyPatch, fresh_kernels: None, allowed: int
) -> None:
    # the first batch of a large network may cost more in Python than the whole build
    local = _local()
    options = SamplerOptions(samples=128, burn_in=64, seed=2, chains=1)
    monkeypatch.setenv("MLNCLA_KERNELS", "compile")
    compiled = gibbs(local, options)
    for entry in ENTRIES:
        monkeypatch.setattr(entry, "_ready", False)
    monkeypatch.setenv("MLNCLA_KERNELS", "auto")
    # the budget runs out ``allowed`` rows into the first batch
    monkeypatch.setattr(kernels._Outlook, "allows_python", lambda self, more=0: more < allowed)
    build = _FakeBuild(10**6)
    monkeypatch.setattr(kernels, "_build", build)
    rows: list[int] = []
    call_python = kernels.Kernel.call_python

    def counted(self: kernels.Kernel, *args: object) -> object:
        if self is kernels.gibbs_sweeps:
            rows.append(len(args[2]))  # type: ignore[arg-type]
        return call_python(self, *args)

    monkeypatch.setattr(kernels.Kernel, "call_python", counted)
    changed = gibbs(local, options)
    assert build.waited and kernels.gibbs_sweeps.compiled
    assert rows == [kernels.PYTHON_ROWS] * (allowed // kernels.PYTHON_ROWS)
    _assert_same(changed, compiled)


def test_kernels_missing_from_the_cache_start_one_build_and_run_in_python(
    monkeypatch: pytest.MonkeyPatch, fresh_kernels: None, caplog: pytest.LogCaptureFixture
) -> None:
    monkeypatch.setenv("MLNCLA_KERNELS", "auto")
    build = _FakeBuild(10**6, started=False)
    monkeypatch.setattr(kernels, "_build", build)
    monkeypatch.setattr(kernels.Kernel, "_load", lambda self, signature: False)
    with caplog.at_level(logging.WARNING, logger="mlncla.inference.kernels"):
        solution = gibbs(_local(), FEW)
    assert build.starts == 1
    assert not any(entry.compiled for entry in ENTRIES)
    assert np.all((solution.marginals > 0) & (solution.marginals < 1))


def test_the_notice_is_one_line_said_once(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    started: list[object] = []
    monkeypatch.setattr(kernels, "start_build", started.append)
    build = kernels._Build()
    with caplog.at_level(logging.WARNING, logger="mlncla.inference.kernels"):
        build.start()
        build.start()
    assert started == [kernel_build.cache_directory()]
    assert [r.getMessage() for r in caplog.records] == [kernels.NOTICE]
    assert "\n" not in kernels.NOTICE and "background" in kernels.NOTICE


def test_without_a_cache_nothing_is_built_and_the_kernels_compile_here(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    monkeypatch.setattr(kernels, "cache_directory", lambda: None)
    monkeypatch.setattr(kernels, "start_build", lambda directory: pytest.fail("started"))
    build = kernels._Build()
    with caplog.at_level(logging.WARNING, logger="mlncla.inference.kernels"):
        build.start()
    assert build.finished() and not caplog.records


def test_a_build_under_way_elsewhere_is_waited_for_not_read(
    monkeypatch: pytest.MonkeyPatch, fresh_kernels: None, tmp_path: Path
) -> None:
    # another process holds the lock: its cache files may be half-way, load none of them
    monkeypatch.setenv("MLNCLA_KERNELS", "auto")
    monkeypatch.setattr(kernels, "cache_directory", lambda: tmp_path)
    monkeypatch.setattr(kernels, "_build", kernels._Build())
    monkeypatch.setattr(kernels, "start_build", lambda directory: None)
    monkeypatch.setattr(kernels.Kernel, "_load", lambda self, signature: pytest.fail("loaded"))
    with kernel_build.holding_build_lock(tmp_path):
        solution = gibbs(_local(), FEW)
    assert not any(entry.compiled for entry in ENTRIES)
    assert np.all((solution.marginals > 0) & (solution.marginals < 1))


def test_a_finished_build_without_the_types_compiles_them_here(
    monkeypatch: pytest.MonkeyPatch, fresh_kernels: None
) -> None:
    monkeypatch.setenv("MLNCLA_KERNELS", "auto")
    monkeypatch.setattr(kernels, "_build", _FakeBuild(0))
    monkeypatch.setattr(kernels.Kernel, "_load", lambda self, signature: False)
    compiled: list[object] = []
    monkeypatch.setattr(kernels, "cache_directory", lambda: None)
    for entry in ENTRIES:
        original = entry.dispatcher.compile
        monkeypatch.setattr(
            entry.dispatcher,
            "compile",
            lambda signature, original=original: compiled.append(signature) or original(signature),
        )
    gibbs(_local(), FEW)
    assert compiled and kernels.gibbs_sweeps.compiled


def test_an_unknown_kernel_mode_is_an_error(
    monkeypatch: pytest.MonkeyPatch, fresh_kernels: None
) -> None:
    monkeypatch.setenv("MLNCLA_KERNELS", "fast")
    with pytest.raises(InferenceError, match="MLNCLA_KERNELS='fast' is not a kernel mode") as error:
        gibbs(_local(), FEW)
    assert isinstance(error.value, ValueError)
    assert error.value.hint == "set it to one of auto (default), compile, python, or unset it"


def test_the_build_lock_is_seen_and_a_second_build_returns_at_once(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    assert not kernel_build.build_running(tmp_path)
    monkeypatch.setattr(kernel_build, "cache_directory", lambda: tmp_path)
    monkeypatch.setattr(kernel_build, "build_kernels", lambda progress=None: pytest.fail("built"))
    with kernel_build.holding_build_lock(tmp_path) as held:
        assert held
        assert kernel_build.build_running(tmp_path)
        assert kernel_build.main([]) == 0
        kernel_build.start_build(tmp_path)  # its launcher finds the lock taken
        assert kernel_build.build_running(tmp_path)
    assert not kernel_build.build_running(tmp_path)


def test_a_build_handed_the_lock_keeps_it_until_done(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import fcntl
    import json

    monkeypatch.setattr(kernel_build, "cache_directory", lambda: tmp_path)
    seen = []

    def build(progress: Callable[[int, int], None] | None = None) -> None:
        assert progress is not None
        seen.append(kernel_build.build_running(tmp_path))
        progress(1, 2)
        progress(2, 2)

    monkeypatch.setattr(kernel_build, "build_kernels", build)
    with open(tmp_path / kernel_build.LOCK_NAME, "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)  # as the launcher does
        handed = os.dup(lock.fileno())  # the build's descriptor; the launcher's closes
    assert kernel_build.main(["--locked", str(handed)]) == 0
    assert seen == [True] and not kernel_build.build_running(tmp_path)
    status = json.loads((tmp_path / kernel_build.STATUS_NAME).read_text())
    assert status["steps_done"] == status["steps"] == 2
    assert status["cpu_s"] > 0 and status["finished"] >= status["started"]


def test_a_failed_build_says_why_in_its_status(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import json

    monkeypatch.setattr(kernel_build, "cache_directory", lambda: tmp_path)

    def build(progress: Callable[[int, int], None] | None = None) -> None:
        raise MemoryError("no room")

    monkeypatch.setattr(kernel_build, "build_kernels", build)
    with pytest.raises(MemoryError):
        kernel_build.main([])
    status = json.loads((tmp_path / kernel_build.STATUS_NAME).read_text())
    assert status["error"] == "MemoryError: no room" and "finished" not in status
    assert not kernel_build.build_running(tmp_path)


def test_a_wait_for_the_build_reports_its_progress_to_the_watchers(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import json

    # the build (another process) writes its status as it goes; the waiting process
    # passes it on at every poll, to the watcher registered only
    statuses = iter([None, {"steps_done": 0, "steps": 6}, {"steps_done": 4, "steps": 6}])

    def running(directory: Path | None) -> bool:
        status = next(statuses, "over")
        if status == "over":
            return False
        path = tmp_path / kernel_build.STATUS_NAME
        if status is None:
            path.unlink(missing_ok=True)
        else:
            path.write_text(json.dumps(status))
        return True

    monkeypatch.setattr(kernels, "cache_directory", lambda: tmp_path)
    monkeypatch.setattr(kernels, "build_running", running)
    monkeypatch.setattr(kernels, "POLL_SECONDS", 0.0)
    build = kernels._Build()
    build.started = True
    seen: list[tuple[int, int]] = []
    with kernel_build.watching_build(lambda done, total: seen.append((done, total))):
        build.wait()
    assert seen == [(0, 6), (4, 6)]
    assert kernel_build._watchers == []
    build.over = False
    statuses = iter([{"steps_done": 5, "steps": 6}])
    build.wait()  # the watcher left with its block
    assert seen == [(0, 6), (4, 6)]


def test_a_status_that_cannot_be_read_is_none(tmp_path: Path) -> None:
    assert kernel_build.read_status(None) is None
    assert kernel_build.read_status(tmp_path) is None
    (tmp_path / kernel_build.STATUS_NAME).write_text('{"steps_done": 2')  # half-written
    assert kernel_build.read_status(tmp_path) is None
    (tmp_path / kernel_build.STATUS_NAME).write_text("[1, 2]")
    assert kernel_build.read_status(tmp_path) is None
