from __future__ import annotations

from pathlib import Path

import pytest

from mlncla.datasets import dataset_path

GOLDEN = Path(__file__).parent / "golden" / "conformance"
SHARED = Path(__file__).resolve().parents[2] / "shared"


def conformance_cases() -> list[Path]:
    return sorted(p for p in GOLDEN.iterdir() if p.is_dir())


@pytest.fixture
def zhu2014() -> Path:
    return dataset_path("zhu2014")
