"""A generated relational dataset of UW-CSE's size and shape, for memory benchmarks.

UW-CSE (Richardson & Domingos 2006) describes a computer science department: people
(professors and students), courses, publications, projects, quarters; 22 predicates,
about 1,300 constants over its five folds, and a hand-written model of clauses with up to
three variables. It is not redistributed here; this module writes a dataset with the same
kinds of domains, predicates and clauses, at the sizes given by :class:`Shape` (whose
defaults are the published parameters of the benchmark), drawn from a fixed seed:

* each student has an advisor with probability ``advised``, drawn from the professors,
  and a temporary advisor otherwise with probability ``temporary``;
* each publication has one to three authors, a professor and his or her students first;
* each course is taught by a professor in one to two quarters, with one to two students
  as teaching assistants, each with probability ``assisted``;
* ``same*`` predicates are the identity on their domain (as in UW-CSE).

``python benchmarks/relational_data.py FOLDER`` writes ``uwcse.mln`` and ``uwcse.db``.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

__all__ = ["Shape", "relational_dataset"]

PHASES = ("Pre_Quals", "Post_Quals", "Post_Generals")
POSITIONS = ("Faculty", "Faculty_adjunct", "Faculty_emeritus", "Faculty_visiting")
LEVELS = ("Level_100", "Level_300", "Level_400", "Level_500")

DECLARATIONS = """\
professor(person)
student(person)
advisedBy(person, person)
tempAdvisedBy(person, person)
hasPosition(person, position)
inPhase(person, phase)
yearsInProgram(person, years)
taughtBy(course, person, quarter)
ta(course, person, quarter)
courseLevel(course, level)
publication(title, person)
projectMember(project, person)
sameCourse(course, course)
samePerson(person, person)
sameProject(project, project)
sameTitle(title, title)
sameQuarter(quarter, quarter)
sameLevel(level, level)
samePhase(phase, phase)
samePosition(position, position)
sameYears(years, years)
sameArea(area, area)
"""
# 19 clauses of UW-CSE's kinds (up to three variables); with the 22 unit clauses, 41.
CLAUSES = """\
advisedBy(s, p) => student(s)
advisedBy(s, p) => professor(p)
tempAdvisedBy(s, p) => student(s)
tempAdvisedBy(s, p) => professor(p)
advisedBy(s, p) => !tempAdvisedBy(s, p)
professor(p) => !student(p)
hasPosition(p, f) => professor(p)
inPhase(s, h) => student(s)
yearsInProgram(s, y) => student(s)
taughtBy(c, p, q) => professor(p)
ta(c, s, q) => student(s)
publication(t, p) ^ publication(t, s) ^ professor(p) ^ student(s) => advisedBy(s, p)
publication(t, p) ^ publication(t, s) => samePerson(p, s) v professor(p) v professor(s)
advisedBy(s, p) ^ advisedBy(s, r) => samePerson(p, r)
advisedBy(s, p) => !advisedBy(p, s)
taughtBy(c, p, q) => !ta(c, p, q)
ta(c, s, q) ^ courseLevel(c, Level_500) => student(s) v !sameQuarter(q, q)
projectMember(j, p) ^ projectMember(j, s) ^ professor(p) => advisedBy(s, p) v professor(s)
inPhase(s, h) ^ student(s) => !professor(s)
"""


@dataclass(frozen=True, kw_only=True)
class Shape:
    """The sizes and rates of the generated dataset (defaults: UW-CSE's size)."""

    professors: int = 60
    students: int = 380
    courses: int = 170
    titles: int = 560
    projects: int = 80
    quarters: int = 12
    years: int = 12
    areas: int = 10
    advised: float = 0.6
    temporary: float = 0.3
    assisted: float = 0.7
    seed: int = 0

    @property
    def constants(self) -> int:
        return (
            self.professors + self.students + self.courses + self.titles + self.projects
            + self.quarters + self.years + self.areas + len(PHASES) + len(POSITIONS)
            + len(LEVELS)
        )  # fmt: skip


def _model(shape: Shape) -> str:
    units = "".join(f"{line.split('(')[0]}({_variables(line)})\n" for line in _declared())
    return DECLARATIONS + units + CLAUSES


def _declared() -> list[str]:
    return [line for line in DECLARATIONS.splitlines() if line]


def _variables(declaration: str) -> str:
    arity = declaration.count(",") + 1
    return ", ".join(f"a{i}" for i in range(arity))


def relational_dataset(shape: Shape = Shape()) -> tuple[str, str]:
    """The model (declarations, 22 unit clauses and 19 others) and its evidence database.

    >>> model, evidence = relational_dataset(Shape(professors=2, students=3, courses=2,
    ...     titles=3, projects=1, quarters=2, years=2, areas=1))
    >>> model.count("\\n"), "samePerson(Person0, Person0)" in evidence
    (63, True)
    """
    rng = np.random.default_rng(shape.seed)
    people = [f"Person{i}" for i in range(shape.professors + shape.students)]
    professors, students = people[: shape.professors], people[shape.professors :]
    courses = [f"Course{i}" for i in range(shape.courses)]
    titles = [f"Title{i}" for i in range(shape.titles)]
    projects = [f"Project{i}" for i in range(shape.projects)]
    quarters = [f"Quarter{i}" for i in range(shape.quarters)]
    years = [f"Year_{i + 1}" for i in range(shape.years)]
    areas = [f"Area{i}" for i in range(shape.areas)]
    facts: list[str] = []
    facts += [f"professor({p})" for p in professors]
    facts += [f"student({s})" for s in students]
    facts += [f"hasPosition({p}, {POSITIONS[rng.integers(len(POSITIONS))]})" for p in professors]
    advisor: dict[str, str] = {}
    for s in students:
        facts.append(f"inPhase({s}, {PHASES[rng.integers(len(PHASES))]})")
        facts.append(f"yearsInProgram({s}, {years[rng.integers(len(years))]})")
        p = professors[rng.integers(len(professors))]
        draw = rng.random()
        if draw < shape.advised:
            advisor[s] = p
            facts.append(f"advisedBy({s}, {p})")
        elif draw < shape.advised + shape.temporary:
            facts.append(f"tempAdvisedBy({s}, {p})")
    advisees: dict[str, list[str]] = {}
    for s, p in advisor.items():
        advisees.setdefault(p, []).append(s)
    for t in titles:
        p = professors[rng.integers(len(professors))]
        pool = advisees.get(p, []) or students
        extra = rng.choice(pool, size=min(len(pool), int(rng.integers(0, 3))), replace=False)
        for author in (p, *extra.tolist()):
            facts.append(f"publication({t}, {author})")
    for c in courses:
        facts.append(f"courseLevel({c}, {LEVELS[rng.integers(len(LEVELS))]})")
        p = professors[rng.integers(len(professors))]
        for q in rng.choice(quarters, size=int(rng.integers(1, 3)), replace=False).tolist():
            facts.append(f"taughtBy({c}, {p}, {q})")
            if rng.random() < shape.assisted:
                for s in rng.choice(students, size=int(rng.integers(1, 3)), replace=False):
                    facts.append(f"ta({c}, {s}, {q})")
    for j in projects:
        p = professors[rng.integers(len(professors))]
        members = [p, *advisees.get(p, [])[:3]]
        facts += [f"projectMember({j}, {m})" for m in members]
    for name, pool in (
        ("sameCourse", courses), ("samePerson", people), ("sameProject", projects),
        ("sameTitle", titles), ("sameQuarter", quarters), ("sameLevel", LEVELS),
        ("samePhase", PHASES), ("samePosition", POSITIONS), ("sameYears", years),
        ("sameArea", areas),
    ):  # fmt: skip
        facts += [f"{name}({c}, {c})" for c in pool]
    return _model(shape), "\n".join(facts) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("folder", type=Path)
    folder = parser.parse_args().folder
    folder.mkdir(parents=True, exist_ok=True)
    model, evidence = relational_dataset()
    (folder / "uwcse.mln").write_text(model)
    (folder / "uwcse.db").write_text(evidence)
    print(asdict(Shape()), f"{Shape().constants} constants")


if __name__ == "__main__":
    main()
