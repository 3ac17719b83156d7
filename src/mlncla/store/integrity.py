"""``mlncla kb verify``: every check the file can be put through, step by step.

Opening a knowledge base checks the SQLite file and the last step only
(:func:`mlncla.store.schema.check_file`); :func:`verify_file` checks everything, and goes
on after damage to say which steps are sound:

1. SQLite's ``PRAGMA quick_check`` (every b-tree page well formed), both tables present,
   the ``meta`` table's checksum, the configuration parses;
2. for every step: its checksum, that its inputs, report and knowledge decode, that its
   number follows the one before and its base is the step before it;
3. that every step's knowledge rebuilds: a snapshot parses, a delta applies to its base
   step's rebuilt knowledge (a step after a damaged one cannot, up to the next snapshot).

Nothing is written: an older file (schema version below 5, without checksums) is decoded
and rebuilt but not checksummed, and the report says so.
"""

from __future__ import annotations

import json
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mlncla.errors import MlnclaError
from mlncla.knowledge.config import LearnerConfig
from mlncla.knowledge.knowledge_list import KnowledgeList
from mlncla.store.connections import Connections, StoreHooks, StoreOptions
from mlncla.store.errors import KnowledgeBaseDamagedError, KnowledgeBaseError
from mlncla.store.rows import COLUMNS, StoredStep, meta_checksum
from mlncla.store.schema import (
    CHECKSUMMED_FROM,
    SCHEMA_VERSION,
    quick_check,
    read_meta,
    tables,
)

__all__ = ["StepCheck", "Verification", "verify_file"]


@dataclass(frozen=True, slots=True)
class StepCheck:
    """What :func:`verify_file` found about one step (``problem`` None: sound)."""

    number: int
    kind: str
    stored: str  # "snapshot", "delta on step N", or "?" when the row is unreadable
    problem: str | None = None

    @property
    def sound(self) -> bool:
        """True when no problem was found in the step."""
        return self.problem is None


@dataclass(frozen=True, slots=True)
class Verification:
    """The file's problems (quick check, tables, meta) and each step's check."""

    path: Path
    problems: tuple[str, ...]
    steps: tuple[StepCheck, ...]
    checksummed: bool = True

    @property
    def sound(self) -> bool:
        """True when the file has no problem, at least one step, and every step is sound."""
        return not self.problems and bool(self.steps) and all(s.sound for s in self.steps)

    @property
    def damaged_steps(self) -> list[int]:
        """The numbers of the steps with a problem, in order."""
        return [s.number for s in self.steps if not s.sound]

    def to_json(self) -> dict[str, Any]:
        """The report as a JSON-ready dict: ``path``, ``sound``, ``checksummed``, ``problems``, and
        per step ``step``, ``kind``, ``stored`` and ``problem``."""
        return {
            "path": str(self.path),
            "sound": self.sound,
            "checksummed": self.checksummed,
            "problems": list(self.problems),
            "steps": [
                {"step": s.number, "kind": s.kind, "stored": s.stored, "problem": s.problem}
                for s in self.steps
            ],
        }


def _problem(error: KnowledgeBaseDamagedError, path: Path) -> str:
    """The damage message without the leading ``PATH is damaged: ``."""
    return error.message.removeprefix(f"{path} is damaged: ")


def verify_file(path: str | Path, options: StoreOptions | None = None) -> Verification:
    """Check every part and every step of the knowledge base at ``path`` (see the module).

    Raises
    ------
    KnowledgeBaseError
        If ``path`` is not a knowledge base, or cannot be read at all (damage is not
        raised but reported in the result).
    """
    path = Path(path)
    if not path.is_file():
        raise KnowledgeBaseError(
            f"no knowledge base at {path}", hint="create one with 'mlncla kb init'"
        )
    connections = Connections(path, options or StoreOptions(), StoreHooks())
    problems: list[str] = []
    try:
        with connections.guard("verifying the knowledge base"):
            connection = connections.get()
        try:
            with connections.guard("verifying the knowledge base"):
                quick_check(connection, path)
        except KnowledgeBaseDamagedError as error:
            problems.append(_problem(error, path))
        try:
            checksummed = _check_meta(connections, problems)
        except KnowledgeBaseDamagedError as error:
            problems.append(_problem(error, path))
            return Verification(path, tuple(dict.fromkeys(problems)), ())
        steps = _check_steps(connections, checksummed, problems)
    finally:
        connections.close()
    # (A file SQLite cannot read at all fails every check alike: say it once.)
    return Verification(path, tuple(dict.fromkeys(problems)), tuple(steps), checksummed)


def _check_meta(connections: Connections, problems: list[str]) -> bool:
    """Check the tables and ``meta``; True if the file has checksums (version 5 on)."""
    path = connections.path
    with connections.guard("verifying the knowledge base"):
        found = tables(connections.get())
        if not found & {"meta", "steps"}:
            raise KnowledgeBaseError(
                f"{path} is not an mlncla knowledge base (an SQLite file without its tables)",
                hint="check the path; knowledge bases are made by 'mlncla kb init'",
            )
        if "steps" not in found:
            raise KnowledgeBaseDamagedError(f"{path} is damaged: table steps: missing")
        if "meta" not in found:
            problems.append("table meta: missing")
            return False
        meta = read_meta(connections.get())
    version = meta.get("schema_version")
    checksummed = version is not None and version.isdigit() and int(version) >= CHECKSUMMED_FROM
    if version is None or not version.isdigit() or int(version) > SCHEMA_VERSION:
        problems.append(f"the meta table: schema version {version!r}")
    elif checksummed and meta.get("checksum") != meta_checksum(meta.items()):
        problems.append("the meta table (schema version, configuration): checksum mismatch")
    try:
        LearnerConfig(**json.loads(meta["config"]))
    except (KeyError, ValueError, TypeError, MlnclaError) as error:
        problems.append(f"the configuration: it does not parse ({error})")
    return checksummed


# What older files lack, read as their upgrade would write it (see store.schema).
_MISSING = {
    "base": "CASE WHEN number > 0 THEN number - 1 END",
    "depth": "0",
    "checksum": "''",
}


def _select(connection: sqlite3.Connection) -> str:
    present = {str(row[1]) for row in connection.execute("PRAGMA table_info(steps)")}
    columns = [c if c in present else _MISSING.get(c, "NULL") for c in COLUMNS.split(", ")]
    return f"SELECT {', '.join(columns)} FROM steps WHERE number = ?"


def _read(connection: sqlite3.Connection, select: str, number: int) -> StoredStep:
    return StoredStep(*connection.execute(select, (number,)).fetchone())


def _check_steps(
    connections: Connections, checksummed: bool, problems: list[str]
) -> list[StepCheck]:
    path = connections.path
    try:
        with connections.guard("verifying the steps"):
            connection = connections.get()
            numbers = [int(n) for (n,) in connection.execute("SELECT number FROM steps ORDER BY 1")]
            select = _select(connection)
    except KnowledgeBaseDamagedError as error:
        problems.append(_problem(error, path))
        return []
    if not numbers:
        problems.append("table steps: it holds no step (not even step 0)")
    elif numbers != list(range(len(numbers))):
        missing = sorted(set(range(numbers[-1] + 1)) - set(numbers))
        problems.append(f"table steps: steps {missing[:10]} are missing")
    checks: list[StepCheck] = []
    previous: tuple[int, KnowledgeList | None] = (-1, None)
    for number in numbers:
        kind, stored, knowledge = "?", "?", None
        try:
            with connections.guard(f"reading step {number}"):
                row = _read(connection, select, number)
            kind = str(row.kind)
            stored = "snapshot" if row.depth == 0 else f"delta on step {row.base}"
            if checksummed:
                row.verified(path)
            for column in ("inputs", "report"):
                row.decode(path, column)
            expected_base = None if number == 0 else number - 1
            if row.base != expected_base:
                raise KnowledgeBaseDamagedError(
                    f"{path} is damaged: step {number}: its base is {row.base!r}, "
                    f"not {expected_base}"
                )
            if row.depth == 0:
                knowledge = row.rebuild(path, None)
            elif previous[0] == row.base and previous[1] is not None:
                knowledge = row.rebuild(path, previous[1])
            else:
                raise KnowledgeBaseDamagedError(
                    f"{path} is damaged: step {number}: its knowledge cannot be rebuilt: it is "
                    f"a delta on step {row.base}, which is damaged"
                )
            checks.append(StepCheck(number, kind, stored))
        except (KnowledgeBaseDamagedError, TypeError) as error:
            problem = (
                _problem(error, path).removeprefix(f"step {number}: ")
                if isinstance(error, KnowledgeBaseDamagedError)
                else f"a column has a wrong type ({error})"
            )
            checks.append(StepCheck(number, kind, stored, problem))
        previous = (number, knowledge)
    return checks
