"""Datasets of objects: a model, training and test evidence in per-object blocks, truth.

Every ground atom's first argument is its object. Training evidence is split per object,
so experiments can feed objects to a learner in any order. A folder holding a model
(``.mln``), ``train.db``, ``test.db`` and ``test_truth.db`` with that shape loads with no
code change.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mlncla.model.evidence import Database, GroundLiteral
from mlncla.model.mln import MLN
from mlncla.model.signature import Domain
from mlncla.syntax import load_database, load_mln

__all__ = ["ObjectDataset", "load_object_dataset"]


def _by_object(database: Database) -> dict[str, Database]:
    blocks: dict[str, list[GroundLiteral]] = {}
    for literal in database.literals:
        if not literal.args:
            raise ValueError(f"{literal.predicate} has no object argument")
        blocks.setdefault(literal.args[0], []).append(literal)
    return {name: Database(tuple(lits), database.source) for name, lits in blocks.items()}


@dataclass(frozen=True, eq=False)
class ObjectDataset:
    """A dataset of objects, as :func:`load_object_dataset` reads it.

    Attributes
    ----------
    name
        The dataset's name (default: its folder's).
    folder
        The folder it was loaded from.
    mln
        The model.
    query
        The predicate to predict.
    train
        The training atoms, one database per training object, in file order.
    test
        The test evidence (all objects in one database).
    truth
        The true query atoms of the test objects.
    """

    name: str
    folder: Path
    mln: MLN
    query: str
    train: Mapping[str, Database]  # per training object, in file order
    test: Database
    truth: Database

    @property
    def train_objects(self) -> tuple[str, ...]:
        """The training objects' names, in file order."""
        return tuple(self.train)

    @property
    def test_objects(self) -> tuple[str, ...]:
        """The test objects' names, in order of first appearance in the test evidence."""
        return tuple(dict.fromkeys(lit.args[0] for lit in self.test.literals))

    def training(self, objects: Iterable[str], predicates: Iterable[str] | None = None) -> Database:
        """The training atoms of ``objects`` (optionally only of ``predicates``), one database."""
        keep = None if predicates is None else set(predicates)
        literals = [
            lit
            for name in objects
            for lit in self.train[name].literals
            if keep is None or lit.predicate in keep
        ]
        return Database(tuple(literals))

    def test_evidence(self, predicates: Iterable[str] | None = None) -> Database:
        """The test evidence, optionally only the atoms of ``predicates``."""
        keep = None if predicates is None else set(predicates)
        return Database(
            tuple(lit for lit in self.test.literals if keep is None or lit.predicate in keep)
        )

    def synthetic(self, count: int, *, seed: int = 0, noise: float = 0.1) -> Database:
        """``count`` synthetic training objects ``S1``, ``S2``, ...: each copies the atoms
        of a random training object, and each of its non-query atoms is, with probability
        ``noise``, replaced by another constant of the same argument (another visual
        attribute, weight bin, ...). For learning at scale; the query atoms stay those of
        the copied object.

        >>> data = load_object_dataset(Path(__file__).parent / "zhu2014",
        ...                            model="affordance.mln", query="HasAffordance")
        >>> db = data.synthetic(3, seed=1)
        >>> sorted({lit.args[0] for lit in db.literals})
        ['S1', 'S2', 'S3']

        Raises
        ------
        ValueError
            If ``count`` < 1 or ``noise`` is not in [0, 1].
        """
        if count < 1 or not 0.0 <= noise <= 1.0:
            raise ValueError(f"count must be >= 1 and noise in [0, 1] (got {count}, {noise})")
        rng = np.random.default_rng(seed)
        names = self.train_objects
        literals: list[GroundLiteral] = []
        for k, pick in enumerate(rng.integers(len(names), size=count), start=1):
            name = f"S{k}"
            seen: set[tuple[str, tuple[str, ...]]] = set()
            for lit in self.train[names[pick]].literals:
                args = (name, *lit.args[1:])
                if lit.predicate != self.query and len(args) > 1 and rng.random() < noise:
                    domain = self.mln.signature.predicate(lit.predicate).domains[-1]
                    constants = self.mln.signature.domain(domain).constants
                    args = (name, *lit.args[1:-1], constants[rng.integers(len(constants))])
                if (lit.predicate, args) not in seen:
                    seen.add((lit.predicate, args))
                    literals.append(GroundLiteral(lit.predicate, args, lit.truth))
        return Database(tuple(literals))

    def true_atoms(self) -> frozenset[str]:
        """``"Pred(A,B)"`` names of the true query atoms of the test objects."""
        return frozenset(
            f"{lit.predicate}({','.join(lit.args)})"
            for lit in self.truth.literals
            if lit.predicate == self.query and lit.truth == 1
        )


def load_object_dataset(
    folder: str | Path,
    *,
    name: str | None = None,
    model: str = "model.mln",
    query: str,
    train: str = "train.db",
    test: str = "test.db",
    truth: str = "test_truth.db",
    drop_constants: Mapping[str, Sequence[str]] | None = None,
) -> ObjectDataset:
    """Load a dataset folder; ``drop_constants`` removes constants from declared domains
    (and every atom that uses them)."""
    folder = Path(folder)
    mln = load_mln(folder / model)
    dropped = {d: set(names) for d, names in (drop_constants or {}).items() if names}
    train_db = load_database(folder / train)
    if dropped:
        sig = mln.signature
        domains = tuple(
            Domain(
                d.name,
                tuple(c for c in d.constants if c not in dropped.get(d.name, ())),
                d.declared,
                d.span,
            )
            for d in sig.domains
        )
        mln = MLN.from_templates(type(sig)(domains, sig.predicates), mln.templates)

        def keep(literal: GroundLiteral) -> bool:
            decl = mln.signature.predicate(literal.predicate)
            return not any(
                c in dropped.get(d, ()) for c, d in zip(literal.args, decl.domains, strict=True)
            )

        train_db = Database(tuple(filter(keep, train_db.literals)), train_db.source)
    return ObjectDataset(
        name=name or folder.name,
        folder=folder,
        mln=mln,
        query=query,
        train=_by_object(train_db),
        test=load_database(folder / test),
        truth=load_database(folder / truth),
    )
