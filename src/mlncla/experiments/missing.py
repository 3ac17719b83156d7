"""Study ``missing``: test objects with k of their property predicates unobserved.

A robot rarely sees every property of a new object. After the constants experiment's
8 steps of 5 objects (and for batch discriminative learning on all 40 objects), each test
object hides k of its property predicates (IsA, HasVisualAttribute, HasWeight, HasSize),
drawn at random per object; HasAffordance is then queried under three assumptions about
the hidden atoms:

- ``open``: every atom ``P(o, v)`` of a hidden predicate is unknown (``?P(o, v)``), and
  inference sums over all 2^|v| joint values, most of them impossible for a property
  that has exactly one value;
- ``closed``: the hidden atoms are absent, and absent means false (closed world is
  asked for explicitly, so it holds even when every object hides the predicate);
- ``functional``: as ``open``, but the predicates whose value argument is functional on
  the training data (every training object has exactly one value: HasWeight and HasSize
  here) are declared exactly-one blocks (``HasWeight(object, weight!)``) in the model used
  for the query, so the hidden value is averaged over with the model's own probabilities.

Scores per run, learner, assumption and k: ROC AUC pooled over every test (object,
affordance) pair and the conditional log-likelihood (mean per atom) of HasAffordance.
The hidden sets are paired: one random order of the properties per object and run, the
first k hidden, the same for every learner and assumption (and nested over k).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Any

import numpy as np

from mlncla.datasets import ObjectDataset
from mlncla.experiments.common import LearnerSettings, dataset, learner_configs, score
from mlncla.experiments.metrics import conditional_log_likelihood
from mlncla.inference import infer
from mlncla.knowledge import CumulativeLearner
from mlncla.knowledge.elements import working_signature
from mlncla.learning import learn_weights
from mlncla.model.evidence import Database, Evidence, GroundLiteral, Truth, extend_signature
from mlncla.model.mln import MLN
from mlncla.model.signature import Signature
from mlncla.options import Each, Flag, Integer, OneOf, validate

__all__ = [
    "ASSUMPTIONS",
    "PROPERTIES",
    "MissingConfig",
    "functional_properties",
    "hidden_orders",
    "masked_evidence",
    "missing_run",
    "with_blocks",
]

ASSUMPTIONS = ("open", "closed", "functional")
PROPERTIES = ("IsA", "HasVisualAttribute", "HasWeight", "HasSize")


@dataclass(frozen=True, kw_only=True)
class MissingConfig(LearnerSettings):
    """``hidden``: the numbers k of property predicates hidden per test object;
    ``test_objects``: score only the first n test objects (0: all 22); ``samples``: per
    sampled component. Components above ``exact_max_atoms`` unknown atoms are sampled:
    16 keeps an object hiding only its weight or size (18 or 19 atoms, 2^19 worlds,
    seconds each to enumerate) off enumeration."""

    runs: int = 5
    hidden: tuple[int, ...] = (0, 1, 2, 3)
    assumptions: tuple[str, ...] = ASSUMPTIONS
    batch_size: int = 5
    baseline: bool = True
    test_objects: int = 0
    samples: int = 1000
    exact_max_atoms: int = 16
    strategies: tuple[str, ...] = ("naive", "laplace")

    def __post_init__(self) -> None:
        super().__post_init__()
        validate(
            self,
            runs=Integer(low=1),
            hidden=Each(Integer(low=0, high=len(PROPERTIES)), nonempty=True),
            assumptions=Each(OneOf(*ASSUMPTIONS), nonempty=True),
            batch_size=Integer(low=1),
            baseline=Flag(),
            test_objects=Integer(low=0),
            samples=Integer(low=1),
            exact_max_atoms=Integer(low=0, high=30),
        )


def functional_properties(data: ObjectDataset, properties: Sequence[str]) -> tuple[str, ...]:
    """The properties every training object has exactly one value of.

    >>> functional_properties(dataset(), PROPERTIES)
    ('HasWeight', 'HasSize')
    """
    functional = []
    for name in properties:
        counts = [
            sum(lit.predicate == name and lit.truth == Truth.TRUE for lit in db.literals)
            for db in data.train.values()
        ]
        if counts and all(c == 1 for c in counts):
            functional.append(name)
    return tuple(functional)


def hidden_orders(
    objects: Sequence[str], properties: Sequence[str], rng: np.random.Generator
) -> dict[str, tuple[str, ...]]:
    """A random order of ``properties`` per object; hiding k hides the first k.

    >>> orders = hidden_orders(["Cup", "Cat"], PROPERTIES, np.random.default_rng(0))
    >>> sorted(orders["Cup"]) == sorted(PROPERTIES)
    True
    """
    return {name: tuple(str(p) for p in rng.permutation(np.array(properties))) for name in objects}


def masked_evidence(
    signature: Signature,
    test: Database,
    hidden: Mapping[str, Sequence[str]],
    assumption: str,
    query: str,
    properties: Sequence[str] = PROPERTIES,
) -> Evidence:
    """The test evidence with each object's ``hidden`` predicates taken out: their atoms
    unknown (``open``, ``functional``) or false (``closed``).

    >>> from mlncla.syntax import parse_database, parse_mln
    >>> mln = parse_mln("Has(object, colour)\\nCan(object, act)\\n1 Has(o,+c) => Can(o,+a)")
    >>> db = parse_database("Has(Cup, Red)\\nHas(Pot, Blue)")
    >>> sig = mln.signature.with_constants({"act": ["Drink"]})
    >>> ev = masked_evidence(sig, db, {"Cup": ("Has",)}, "open", "Can", ("Has",))
    >>> ev.counts("Has")
    {'true': 1, 'false': 1, 'unknown': 2}
    >>> masked_evidence(sig, db, {"Cup": ("Has",)}, "closed", "Can", ("Has",)).counts("Has")
    {'true': 1, 'false': 3, 'unknown': 0}

    Raises
    ------
    ValueError
        An unknown assumption.
    """
    if assumption not in ASSUMPTIONS:
        raise ValueError(f"unknown assumption {assumption!r} (valid: {', '.join(ASSUMPTIONS)})")
    kept = [lit for lit in test.literals if lit.predicate not in hidden.get(lit.args[0], ())]
    # Every hidden atom is listed, false or unknown: an object that hides all its
    # properties still is one, and closed holds when no object shows the predicate.
    truth = Truth.FALSE if assumption == "closed" else Truth.UNKNOWN
    # the value constants the model declares, and any the test evidence brings
    grown = extend_signature(signature, [test])
    for name, predicates in hidden.items():
        for predicate in predicates:
            domain = grown.predicate(predicate).domains[1]
            for value in grown.domain(domain).constants:
                kept.append(GroundLiteral(predicate, (name, value), truth))
    closed = list(properties) if assumption == "closed" else []
    return Evidence.from_databases(
        signature, [Database(tuple(kept), test.source)], query=[query], closed_world=closed
    )


def with_blocks(mln: MLN, predicates: Sequence[str]) -> MLN:
    """The same model with the last argument of each of ``predicates`` an exactly-one
    block (``HasWeight(object, weight!)``); formulas and weights are unchanged."""
    signature = mln.signature
    for name in predicates:
        decl = signature.predicate(name)
        signature = signature.with_predicate(replace(decl, block=decl.arity - 1))
    given = mln.weights_given
    return MLN(signature, mln.templates, mln.formulas, mln.weights, mln.hard, weights_given=given)


@lru_cache(maxsize=2)
def _batch_model(affordances: int) -> MLN:
    """Batch discriminative learning on all training objects: the same in every run, so
    learnt once per process."""
    data = dataset(affordances)
    learned = learn_weights(
        data.mln,
        [data.training(data.train_objects)],
        method="discriminative",
        query=[data.query],
        add_units=False,
    )
    return learned.mln


def _query_mln(learner: CumulativeLearner) -> MLN:
    """The learner's model over only the constants its formulas need (as its own query)."""
    full = learner.to_mln()
    return full.with_signature(working_signature(full.signature, full.templates))


def _test_part(data: ObjectDataset, count: int) -> tuple[Database, frozenset[str]]:
    objects = data.test_objects[:count] if count else data.test_objects
    chosen = set(objects)
    test = Database(
        tuple(lit for lit in data.test.literals if lit.args[0] in chosen), data.test.source
    )
    truth = frozenset(a for a in data.true_atoms() if a[a.index("(") + 1 : a.index(",")] in chosen)
    return test, truth


def _scores(
    models: Mapping[str, MLN],
    test: Database,
    truth: frozenset[str],
    orders: Mapping[str, tuple[str, ...]],
    config: MissingConfig,
    query: str,
    seed: int,
) -> list[dict[str, Any]]:
    """One row per assumption and k for one learner's query model(s)."""
    rows = []
    for k in config.hidden:
        hidden = {name: order[:k] for name, order in orders.items() if k}
        for assumption in config.assumptions:
            mln = models["functional" if assumption == "functional" else "plain"]
            evidence = masked_evidence(mln.signature, test, hidden, assumption, query)
            result = infer(
                mln,
                evidence,
                query=[query],
                seed=seed,
                samples=config.samples,
                exact_max_atoms=config.exact_max_atoms,
            )
            labels = [name in truth for name in result.names()]
            rows.append(
                {
                    "assumption": assumption,
                    "hidden": k,
                    "auc": score(result, truth, config.metric),
                    "cll": conditional_log_likelihood(labels, result.probabilities),
                    "exact": float(np.mean(result.exact)) if len(result.exact) else 1.0,
                    "query_s": result.diagnostics.wall_time,
                }
            )
    return rows


def missing_run(config: MissingConfig, run: int) -> dict[str, Any]:
    """One run: a shuffled order of the training objects, each learner after its last
    step (and the batch model) scored under every assumption and k."""
    data = dataset(config.affordances)
    rng = np.random.default_rng([config.seed, run])
    order = [str(o) for o in rng.permutation(np.array(data.train_objects, dtype=object))]
    steps = [order[i : i + config.batch_size] for i in range(0, len(order), config.batch_size)]
    test, truth = _test_part(data, config.test_objects)
    objects = list(dict.fromkeys(lit.args[0] for lit in test.literals))
    # a stream of its own, so that the hidden sets do not depend on the learners run
    orders = hidden_orders(objects, PROPERTIES, np.random.default_rng([config.seed, run, 1]))
    functional = functional_properties(data, PROPERTIES)
    seed = int(np.random.default_rng([config.seed, run, 2]).integers(2**31))
    models: list[tuple[str, MLN]] = []
    for label, learner_config in learner_configs(config, data.query):
        learner = CumulativeLearner.from_mln(data.mln, learner_config)
        for objects_step in steps:
            learner.learn(evidence=data.training(objects_step))
        models.append((label, _query_mln(learner)))
    if config.baseline:
        models.append(("batch-discriminative", _batch_model(config.affordances)))
    rows: list[dict[str, Any]] = []
    for label, mln in models:
        pair = {"plain": mln, "functional": with_blocks(mln, functional)}
        for row in _scores(pair, test, truth, orders, config, data.query, seed):
            rows.append({"run": run, "learner": label, **row})
    return {"run": run, "order": order, "hidden": orders, "functional": functional, "rows": rows}
