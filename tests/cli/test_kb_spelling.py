"""``mlncla kb`` over the knowledge-base API: an atom to explain spaced in any way, the
step report as JSON, export through ``kb.export``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mlncla.cli import main

MODEL = (
    "HasShape(object, shape)\nHasAffordance(object, action)\n"
    "HasShape(o, +s) => HasAffordance(o, +a)\n"
)
TRAIN = "HasShape(Mug, Cylinder)\nHasAffordance(Mug, Pour)\nHasShape(Ball, Sphere)\n"
SCENE = "HasShape(Jug, Cylinder)\n"


@pytest.fixture
def kb(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> Path:
    (tmp_path / "m.mln").write_text(MODEL)
    (tmp_path / "train.db").write_text(TRAIN)
    (tmp_path / "scene.db").write_text(SCENE)
    path = tmp_path / "robot.kb"
    assert main(["kb", "init", str(path), "--mln", str(tmp_path / "m.mln"), "--query",
                 "HasAffordance"]) == 0  # fmt: skip
    capsys.readouterr()
    return path


@pytest.mark.parametrize(
    "atom", ["HasAffordance(Jug,Pour)", "HasAffordance(Jug, Pour)", " HasAffordance( Jug , Pour )"]
)
def test_kb_query_explains_any_spelling(
    kb: Path, atom: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["kb", "learn", str(kb), "--db", str(kb.parent / "train.db"),
                 "--format", "json"]) == 0  # fmt: skip
    report = json.loads(capsys.readouterr().out)
    assert (report["step"], report["base"], report["mode"]) == (1, 0, "weights")
    evidence = str(kb.parent / "scene.db")
    assert main(["kb", "query", str(kb), "-e", evidence, "--explain", atom]) == 0
    out, err = capsys.readouterr()
    assert "HasAffordance(Jug,Pour) " in out
    assert err.startswith("HasAffordance(Jug,Pour): P = ")
    # the answer to a file: the explanation is the command's output, as infer's
    answer = kb.parent / "scene.result"
    assert main(["kb", "query", str(kb), "-e", evidence, "--explain", atom, "-o", str(answer)]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("HasAffordance(Jug,Pour): P = ") and not err
    assert "HasAffordance(Jug,Pour) " in answer.read_text()


def test_kb_export_writes_what_the_api_exports(
    kb: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["kb", "learn", str(kb), "--db", str(kb.parent / "train.db")]) == 0
    capsys.readouterr()
    out = kb.parent / "out.mln"
    assert main(["kb", "export", str(kb), "-o", str(out)]) == 0
    assert capsys.readouterr().out == f"wrote {out}\n"
    assert "HasShape(o, Sphere) => HasAffordance(o, Pour)" in out.read_text()
