"""Every example of README.md and docs/*.md runs and prints what the page shows.

Two kinds of fenced blocks are examples:

- ````console````: shell commands after ``$ `` (a line ending in ``\\`` continues the
  command), each followed by its output. A block runs as one ``bash`` script (so a
  variable set in it lasts to its end), stdout and stderr together, in a folder of the
  page's own where ``D`` and ``E`` are the bundled data folders (``mlncla datasets
  zhu2014`` and ``examples``).
- ````pycon````: Python sessions (``>>>`` and ``...`` prompts), run by :mod:`doctest` in
  one namespace per page, in the same folder.
- A ````python```` script after the comment ``<!-- example: serve KB -->``: a client of
  ``mlncla serve KB`` (a knowledge base an earlier block of the page made), run with the
  server's address in ``MLNCLA_URL``; its output is the ````text```` block after it.

Blocks of a page run in order, sharing the folder (a file one block writes, the next
reads). In a shown output, a line ``...`` stands for any lines and ``...`` within a line
for any text; times (``0.023 s``, ``51 ms``) and the data folders' paths (shown as
``$D/`` and ``$E/``) are compared without their values. Other blocks (``sh``,
``text``, ``python`` without prompts) are not run.
"""

from __future__ import annotations

import doctest
import os
import re
import subprocess
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import pytest

from mlncla.datasets import dataset_path

ROOT = Path(__file__).resolve().parents[2]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
_FENCE = re.compile(r"^```(\w*)\s*$")
_TIME = re.compile(r"\b\d+(?:\.\d+)?(?:e-?\d+)? ?(?:ms|s)\b")


@dataclass(frozen=True)
class Block:
    page: Path
    line: int  # of the opening fence
    kind: str  # "console", "pycon" or "serve"
    text: str
    expected: str = ""  # a "serve" script's output
    served: str = ""  # the knowledge base it serves

    @property
    def name(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


_SERVE = re.compile(r"^<!-- example: serve (\S+) -->$")


def blocks(page: Path) -> list[Block]:
    """The example blocks of a page, in order."""
    found: list[Block] = []
    kind = None
    start = 0
    served = None  # the knowledge base of a client script, and then the script
    lines: list[str] = []
    for number, line in enumerate(page.read_text().splitlines(), 1):
        fence = _FENCE.match(line)
        if kind is None and _SERVE.match(line):
            served = _SERVE.match(line).group(1)  # type: ignore[union-attr]
        elif fence and kind is None:
            kind, start, lines = fence.group(1), number, []
        elif line.strip() == "```" and kind is not None:
            text = "\n".join(lines) + "\n"
            if kind in ("console", "pycon"):
                found.append(Block(page, start, kind, text))
            elif kind == "python" and served is not None:
                found.append(Block(page, start, "serve", text, served=served))
                served = None
            elif kind == "text" and found and found[-1].kind == "serve" and not found[-1].expected:
                found[-1] = replace(found[-1], expected=text)
            kind = None
        elif kind is not None:
            lines.append(line)
    return found


def commands(text: str) -> tuple[list[str], str]:
    """A console block's commands and the output they should print (together).

    >>> commands("$ echo a \\\\\\n  b\\na b\\n$ true\\n")
    (['echo a \\\\\\n  b', 'true'], 'a b\\n')
    """
    found: list[str] = []
    expected = []
    continued = False
    for line in text.splitlines():
        if continued:
            found[-1] += "\n" + line
            continued = line.endswith("\\")
        elif line.startswith("$ "):
            found.append(line[2:])
            continued = line.endswith("\\")
        else:
            expected.append(line)
    return found, "".join(f"{line}\n" for line in expected)


def matches(expected: str, actual: str) -> bool:
    """Whether ``actual`` is what ``expected`` shows (see the module's docstring).

    >>> matches("a\\n...\\nz 0.2 s\\n", "a\\nb\\nc\\nz 1.5 s\\n"), matches("a...c\\n", "abd\\n")
    (True, False)
    """
    parts = []
    for line in _normal(expected).splitlines():
        if line.strip() == "...":
            parts.append(r"(?:[^\n]*\n)*?")
        else:
            pieces = [re.escape(p) for p in line.split("...")]
            parts.append("[^\n]*".join(pieces) + r"\n")
    return re.fullmatch("".join(parts), _normal(actual)) is not None


def _normal(text: str) -> str:
    lines = [_TIME.sub("<time>", line.rstrip()) for line in text.splitlines()]
    while lines and not lines[-1]:
        lines.pop()
    return "".join(f"{line}\n" for line in lines)


@dataclass
class _Page:
    folder: Path
    ran: int = 0  # blocks run so far
    names: dict[str, Any] = field(default_factory=dict)


_STATE: dict[Path, _Page] = {}


@pytest.fixture(scope="session")
def environment() -> dict[str, str]:
    env = dict(os.environ)
    env["D"] = str(dataset_path("zhu2014"))
    env["E"] = str(dataset_path("examples"))
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env['PATH']}"
    env["PYTHONUNBUFFERED"] = "1"  # stdout and stderr in the order they were written
    env["COLUMNS"] = "100"
    return env


def _run(block: Block, page: _Page, env: dict[str, str]) -> None:
    if block.kind == "console":
        script, expected = commands(block.text)
        done = subprocess.run(
            ["bash", "-c", "\n".join(script)],
            cwd=page.folder,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            timeout=120,
            check=False,
        )
        actual = done.stdout.replace(env["D"], "$D").replace(env["E"], "$E")
        assert matches(expected, actual), (
            f"{block.name}: the output is not the one shown\n--- shown\n{expected}"
            f"--- printed\n{actual}"
        )
        return
    if block.kind == "serve":
        _serve(block, page, env)
        return
    test = doctest.DocTestParser().get_doctest(block.text, page.names, block.name, None, 0)
    runner = doctest.DocTestRunner(
        optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, verbose=False
    )
    report: list[str] = []
    cwd = Path.cwd()
    os.chdir(page.folder)
    try:
        runner.run(test, out=report.append, clear_globs=False)
    finally:
        os.chdir(cwd)
    page.names.update(test.globs)  # the next block of the page sees these names
    assert runner.failures == 0, f"{block.name}:\n" + "".join(report)


def _serve(block: Block, page: _Page, env: dict[str, str]) -> None:
    from mlncla.service import ServerThread, ServiceOptions

    with ServerThread(page.folder / block.served, options=ServiceOptions(workers=1)) as server:
        done = subprocess.run(
            [sys.executable, "-c", block.text],
            cwd=page.folder,
            env={**env, "MLNCLA_URL": server.url},
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            timeout=120,
            check=False,
        )
    actual = done.stdout.replace(f"{page.folder}{os.sep}", "")
    assert matches(block.expected, actual), (
        f"{block.name}: the output is not the one shown\n--- shown\n{block.expected}"
        f"--- printed\n{actual}"
    )


ALL = [b for page in PAGES for b in blocks(page)]


@pytest.mark.parametrize("block", ALL, ids=[b.name for b in ALL])
def test_example(
    block: Block, environment: dict[str, str], tmp_path_factory: pytest.TempPathFactory
) -> None:
    page = _STATE.get(block.page)
    if page is None:
        page = _STATE[block.page] = _Page(tmp_path_factory.mktemp(block.page.stem))
    ordered = blocks(block.page)
    # A block may need what the page's earlier ones made (when run alone, with -k).
    while page.ran < ordered.index(block):
        _run(ordered[page.ran], page, environment)
        page.ran += 1
    _run(block, page, environment)
    page.ran += 1


def test_there_are_examples() -> None:
    assert any(b.page.name == "README.md" for b in ALL)
    assert {b.kind for b in ALL} == {"console", "pycon", "serve"}
    assert all(b.expected for b in ALL if b.kind == "serve")


def test_readme_is_short() -> None:
    """The README says what mlncla is and how to run it; the rest is in docs/."""
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 200
    start = "\n".join(lines[:20])
    assert "make run" in start
    assert "make test" in start
