"""``-o`` into a missing directory or onto a directory is a clear error, given before the
computation (no work is lost), for every command that writes a file."""

from __future__ import annotations

from pathlib import Path

import pytest

from mlncla.cli import main
from mlncla.cli.options import check_output
from mlncla.errors import OutputFileError

SMALL = "p = {A, B}\nS(p)\nC(p)\n1.5 !S(x) v C(x)\n"


@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    model = tmp_path / "small.mln"
    model.write_text(SMALL)
    train = tmp_path / "train.db"
    train.write_text("S(A)\nC(A)\n!S(B)\n!C(B)\n")
    test = tmp_path / "test.db"
    test.write_text("S(A)\n")
    kb = tmp_path / "kb.sqlite"
    assert main(["kb", "init", str(kb), "--mln", str(model), "--query", "C"]) == 0
    return {"model": model, "train": train, "test": test, "kb": kb, "dir": tmp_path}


def _commands(files: dict[str, Path]) -> dict[str, list[str]]:
    return {
        "infer": ["infer", str(files["model"]), "-e", str(files["test"]), "-q", "C"],
        "learn": ["learn", str(files["model"]), "-t", str(files["train"]), "-q", "C"],
        "learn-structure": ["learn-structure", str(files["model"]), "-t", str(files["train"])],
        "kb export": ["kb", "export", str(files["kb"])],
        "kb query": ["kb", "query", str(files["kb"]), "-e", str(files["test"]), "-q", "C"],
    }


# the module-level names each command computes with: failing loudly if reached
COMPUTATION = {
    "infer": ("mlncla.cli.infer", "infer"),
    "learn": ("mlncla.cli.learn", "learn_weights"),
    "learn-structure": ("mlncla.cli.learn_structure", "learn_structure"),
    "kb export": ("mlncla.cli.kb_actions", "KnowledgeBase"),
    "kb query": ("mlncla.cli.kb_actions", "KnowledgeBase"),
}


@pytest.mark.parametrize("command", sorted(COMPUTATION))
def test_output_into_a_missing_directory_is_refused_before_the_work(
    command: str,
    files: dict[str, Path],
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import importlib

    module, name = COMPUTATION[command]

    def not_reached(*_args: object, **_kwargs: object) -> None:
        raise AssertionError("the computation ran before the output path was checked")

    monkeypatch.setattr(importlib.import_module(module), name, not_reached)
    target = files["dir"] / "missing" / "out.txt"
    capsys.readouterr()
    assert main([*_commands(files)[command], "-o", str(target)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"error: cannot write {target}: the directory {target.parent} does not")
    assert f"mkdir -p {target.parent}" in err
    assert not target.parent.exists()


@pytest.mark.parametrize("command", sorted(COMPUTATION))
def test_output_onto_a_directory_is_refused(
    command: str, files: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    target = files["dir"] / "results"
    target.mkdir()
    capsys.readouterr()
    assert main([*_commands(files)[command], "-o", str(target)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"error: cannot write {target}: it is a directory")
    assert "name a file" in err


@pytest.mark.parametrize("command", sorted(COMPUTATION))
def test_output_to_a_good_path_still_works(
    command: str, files: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    target = files["dir"] / "out.txt"
    assert main([*_commands(files)[command], "-o", str(target)]) == 0
    assert target.read_text()


def test_the_check_is_a_typed_error(tmp_path: Path) -> None:
    with pytest.raises(OutputFileError) as info:
        check_output(tmp_path / "no" / "such" / "file.txt")
    assert isinstance(info.value, OSError)
    assert check_output(tmp_path / "file.txt") == tmp_path / "file.txt"


def test_a_failed_write_is_a_typed_error_naming_the_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import errno

    from mlncla.cli.options import write_output

    def full(*_args: object, **_kwargs: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Path, "write_text", full)
    target = tmp_path / "out.txt"
    with pytest.raises(OutputFileError) as info:
        write_output(target, "x")
    assert str(info.value).startswith(f"cannot write {target}: No space left on device")


def test_output_with_a_name_too_long_for_the_file_system(
    files: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    target = files["dir"] / ("x" * 300)
    capsys.readouterr()
    assert main([*_commands(files)["infer"], "-o", str(target)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"error: cannot write {target}: File name too long")
    assert "hint: use a shorter path" in err
