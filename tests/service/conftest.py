from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

from mlncla.service import ServerThread, ServiceOptions
from mlncla.store import KnowledgeBase
from mlncla.syntax import load_mln
from tests.store.steps import CONFIG


@dataclass
class Service:
    url: str
    kb: Path
    client: httpx.Client


@pytest.fixture
def kb_file(tmp_path: Path, zhu2014: Path) -> Path:
    path = tmp_path / "robot.kb"
    KnowledgeBase.create(path, load_mln(zhu2014 / "affordance.mln"), CONFIG).close()
    return path


def _serve(path: Path, options: ServiceOptions | None = None) -> Iterator[Service]:
    with (
        ServerThread(path, options=options) as server,
        httpx.Client(base_url=server.url, timeout=60) as client,
    ):
        yield Service(server.url, path, client)


@pytest.fixture
def service(kb_file: Path) -> Iterator[Service]:
    """A real uvicorn server on 127.0.0.1 (a free port), stopped after the test."""
    yield from _serve(kb_file)


@pytest.fixture
def small_service(kb_file: Path) -> Iterator[Service]:
    yield from _serve(kb_file, ServiceOptions(max_body_bytes=2_000))
