from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

from mlncla.datasets import dataset_path

# CI replays the same examples every time (a landing must not depend on luck); local runs
# keep exploring new ones. Neither has a per-example deadline: CI machines may be loaded.
settings.register_profile(
    "ci", derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("dev", deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")

GOLDEN = Path(__file__).parent / "golden" / "conformance"
SHARED = Path(__file__).resolve().parents[2] / "shared"


def conformance_cases() -> list[Path]:
    return sorted(p for p in GOLDEN.iterdir() if p.is_dir())


@pytest.fixture(autouse=True, scope="session")
def _private_user_cache(tmp_path_factory: pytest.TempPathFactory) -> None:
    """Parsed models and grammars are cached per user: the tests use a cache of their own
    (subprocesses inherit it), not the user's."""
    os.environ["XDG_CACHE_HOME"] = str(tmp_path_factory.mktemp("user-cache"))
    # Kernels missing from numba's cache are compiled where they are first called, as
    # numba does, not built in a background process that would outlive the run
    # (tests/inference/test_kernels.py tests that mode).
    os.environ.setdefault("MLNCLA_KERNELS", "compile")


@pytest.fixture
def zhu2014() -> Path:
    return dataset_path("zhu2014")
