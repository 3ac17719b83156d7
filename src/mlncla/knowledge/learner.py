"""MLN-CLA: the cumulative learner (paper, section "Method").

A learning step takes new formulas (an MLN), new evidence (databases) or both:

1. compare its predicates, domains and constants with the Knowledge List (known /
   unknown); every predicate of a database must be declared, here or before;
2. grow the Knowledge List: new declarations, constants, and formulas (into categories by
   domain set; '+' templates re-expand over grown domains; a new predicate with no
   formula gets a zero-weight, zero-count unit triplet);
3. the categories the evidence touches become standalone MLNs with their current weights
   and are trained on the step's evidence -- discriminatively on the configured query
   predicates, generatively for a category without any -- or, when the step brings
   nothing unknown (known fraction >= ``structure_threshold``), structure-learned. With
   ``training="joint"`` the touched categories are trained together instead, in one MLN
   that also holds every other category's formulas at their stored weights (fixed), so
   the categories share the explanation of the query atoms; ``"online"`` does the same
   with a few AdaGrad steps instead of a run to the optimum. As
   with Alchemy's ``learnwts``, each formula's Gaussian prior is centred on its current
   (stored) weight, which is how knowledge carries from step to step (the paper's
   w_{t+1} = w_t + dw). A category with query predicates is trained only if the step holds
   atoms of one of them: its database may bring other predicates only (a new formula's),
   and training against an all-false query would wreck what the category knows;
4. the trained triplets (w2, z2) are merged into the Knowledge List with the strategy
   (``laplace`` also stores each trained formula's posterior precision, the curvature of
   the step's penalized objective at w2, and trains the next step with N(w2, 1 / it)).

A step reads only its own databases and the Knowledge List: nothing of an earlier
step's evidence is kept.

:func:`learning_step` is a pure function: the learner's state changes only when it
returns, so a failing step changes nothing.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from mlncla.errors import MlnclaError
from mlncla.knowledge.changes import formula_changes
from mlncla.knowledge.config import PRIOR_MEANS, LearnerConfig
from mlncla.knowledge.counts import evidence_counts
from mlncla.knowledge.elements import StepElements, step_elements, working_signature
from mlncla.knowledge.functional import block_changes, check_step_blocks
from mlncla.knowledge.knowledge_list import (
    FormulaKey,
    KnowledgeList,
    PrecisionMatrix,
    merge_triplets,
)
from mlncla.knowledge.osl import mispredicted, new_clauses, retire, step_modes
from mlncla.knowledge.report import StepReport
from mlncla.knowledge.strategies import (
    TRAINING_MODES,
    Strategy,
    Triplet,
    curvature_of,
)
from mlncla.knowledge.structure_step import structure_step
from mlncla.learning import learn_weights
from mlncla.logic.analysis import predicates as formula_predicates
from mlncla.model.evidence import Database
from mlncla.model.inputs import database_list
from mlncla.model.mln import MLN, FormulaTemplate, unit_template
from mlncla.syntax.printer import format_formula

__all__ = ["PRIOR_MEANS", "TRAINING_MODES", "LearnerConfig", "learning_step"]


def _unit_templates(
    knowledge: KnowledgeList, elements: StepElements, mln: MLN | None
) -> list[FormulaTemplate]:
    """Zero-weight unit clauses for new predicates that no formula mentions."""
    mentioned: set[str] = set()
    for category in knowledge.categories:
        mentioned.update(category.predicates())
    if mln is not None:
        for template in mln.templates:
            mentioned.update(formula_predicates(template.formula))
    units = []
    for name in elements.unknown_predicates:
        if name in mentioned:
            continue
        units.append(unit_template(elements.signature.predicate(name), 0.0))
    return units


def learning_step(
    knowledge: KnowledgeList,
    config: LearnerConfig,
    mln: MLN | None = None,
    databases: Sequence[Database] = (),
) -> tuple[KnowledgeList, StepReport]:
    """One MLN-CLA step; returns the new Knowledge List and the report (pure).

    Raises
    ------
    MlnclaError
        Bad input (undeclared predicate in a database, conflicting declaration, ...);
        nothing is changed.
    """
    started = time.perf_counter()
    databases = database_list(databases)
    if mln is None and not databases:
        raise MlnclaError("a learning step needs an MLN, a database or both")
    strategy = config.strategy_object
    known_templates = frozenset(text for c in knowledge.categories for text in c.texts)
    elements = step_elements(knowledge.signature, mln, databases, known_templates)
    check_step_blocks(elements.signature, databases)
    before = {index: c for c in knowledge.categories for index in [c.index]}
    grown = knowledge.with_signature(elements.signature)
    new_templates = list(mln.templates) if mln is not None else []
    new_templates += _unit_templates(knowledge, elements, mln)
    grown = grown.with_templates(new_templates, strategy) if new_templates else grown
    created = tuple(c.index for c in grown.categories if c.index not in before)
    merged = tuple(
        (index, next(c.index for c in grown.categories if before[index].domains <= c.domains))
        for index in before
        if index not in {c.index for c in grown.categories}
    )
    db_predicates = {lit.predicate for db in databases for lit in db.literals}
    reached = grown.category_of_predicates(db_predicates) if databases else ()
    # A category with query predicates learns only from a step that holds some of their
    # atoms; the others it reaches stay as they are (reported as untrained).
    touched = tuple(i for i in reached if _has_query_atoms(grown, i, config, db_predicates))
    untrained = tuple(i for i in reached if i not in touched)
    known_fraction = elements.known_fraction
    mode = "none"
    methods: dict[int, str] = {}
    trained: dict[FormulaKey, Triplet] = {}
    matrices: dict[int, PrecisionMatrix] = {}
    clauses: tuple[str, ...] = ()
    retired: tuple[str, ...] = ()
    # OSL may learn from a step that reaches no category yet: its clauses make them.
    osl = config.training_mode == "osl" and bool(db_predicates & set(config.query))
    if touched or osl:
        atoms = sum(len(db) for db in databases)
        structure_rule = (
            config.structure_threshold is not None
            and known_fraction >= config.structure_threshold
            and atoms >= config.structure_min_atoms
        )
        if osl:  # OSL learns clauses in every step
            mode = "structure" if structure_rule else "weights"
            grown, trained, matrices, clauses = _osl_step(grown, databases, config, strategy)
            methods = {
                c.index: "osl" for c in grown.categories if _query_of(grown, [c.index], config)
            }
            touched = tuple(methods)
        elif structure_rule:
            mode = "structure"
            grown, trained, clauses = structure_step(grown, touched, databases, config, strategy)
            methods = dict.fromkeys(touched, "structure")
        else:
            mode = "weights"
            if config.unit_clauses:
                for index in touched:
                    units = [q for q in config.query if q in grown.category(index).predicates()]
                    grown = grown.with_units(index, units)
            training = config.training_mode
            if training == "category":
                groups = [[index] for index in touched]
            else:  # discriminative categories together, generative ones together
                with_query = [i for i in touched if _query_of(grown, [i], config)]
                groups = [g for g in (with_query, [i for i in touched if i not in with_query]) if g]
            for group in groups:
                method, found, group_matrices = _train_categories(
                    grown, group, databases, config, strategy, training
                )
                methods.update(dict.fromkeys(group, method))
                trained.update(found)
                matrices.update(group_matrices)
    old_triplets = {k: t for c in grown.categories for k, t in c.triplets.items()}
    merged_triplets, decisions = merge_triplets(
        {k: old_triplets[k] for k in trained if k in old_triplets}, trained, strategy
    )
    merged_triplets = _keep_accumulators(merged_triplets, trained)
    result = grown.with_triplets(merged_triplets).with_precision_matrices(matrices)
    if config.training_mode == "osl" and trained:
        result, retired = retire(result, trained, config.osl_min_weight)
    report = StepReport(
        mode=mode,
        known={
            "predicates": list(elements.known_predicates),
            "domains": list(elements.known_domains),
            "constants": {k: list(v) for k, v in elements.known_constants.items()},
            "formulas": list(elements.known_formulas),
        },
        unknown={
            "predicates": list(elements.unknown_predicates),
            "domains": list(elements.unknown_domains),
            "constants": {k: list(v) for k, v in elements.unknown_constants.items()},
            "formulas": list(elements.unknown_formulas),
        },
        known_fraction=known_fraction,
        categories_touched=tuple(touched),
        categories_untrained=untrained,
        categories_created=created,
        categories_merged=merged,
        methods=methods,
        formulas=formula_changes(knowledge, result, touched, trained, decisions),
        clauses_added=clauses,
        clauses_retired=retired,
        declarations_changed=block_changes(knowledge.signature, elements.signature),
        wall_time=time.perf_counter() - started,
    )
    return result, report


def _keep_accumulators(
    merged: dict[FormulaKey, Triplet], trained: dict[FormulaKey, Triplet]
) -> dict[FormulaKey, Triplet]:
    """The merged triplets with the trained ones' AdaGrad sums of squares: the optimizer's
    state, not knowledge a strategy weighs (whichever weight it keeps, the gradients
    were seen)."""
    return {
        key: (
            triplet
            if trained.get(key) is None or trained[key].accumulator is None
            else replace(triplet, accumulator=trained[key].accumulator)
        )
        for key, triplet in merged.items()
    }


def _has_query_atoms(
    knowledge: KnowledgeList, index: int, config: LearnerConfig, db_predicates: set[str]
) -> bool:
    query = [q for q in config.query if q in knowledge.category(index).predicates()]
    return not query or bool(db_predicates.intersection(query))


def _query_of(knowledge: KnowledgeList, group: Sequence[int], config: LearnerConfig) -> list[str]:
    names = {p for index in group for p in knowledge.category(index).predicates()}
    return [q for q in config.query if q in names]


def _train_categories(
    knowledge: KnowledgeList,
    group: Sequence[int],
    databases: Sequence[Database],
    config: LearnerConfig,
    strategy: Strategy,
    training: str,
) -> tuple[str, dict[FormulaKey, Triplet], dict[int, PrecisionMatrix]]:
    """Train the categories of ``group`` on the step's evidence; their new triplets (and,
    for a full-matrix strategy, each category's new precision matrix).

    ``category`` training writes the one category of the group out as a standalone MLN;
    ``joint`` and ``online`` write out every category and learn only the group's
    formulas, the others' held at their stored weights.
    """
    members = list(group) if training == "category" else [c.index for c in knowledge.categories]
    templates = [t for index in members for t in knowledge.category(index).templates]
    signature = working_signature(knowledge.signature, templates)
    mln, keys = knowledge.to_mln(members, signature=signature)
    names = list(
        dict.fromkeys(p for index in group for p in knowledge.category(index).predicates())
    )
    query = _query_of(knowledge, group, config)
    method = "discriminative" if query else "generative"
    default_stdev = config.prior_stdev or (2.0 if query else 100.0)
    own: dict[FormulaKey, Triplet] = {}
    for index in group:
        own.update(knowledge.category(index).triplets)
    fixed = [j for j, key in enumerate(keys) if key not in own]
    priors = [strategy.prior(own[k], default_stdev) if k in own else None for k in keys]
    # The stored weights are the category MLN's weights, i.e. learn_weights' "input".
    prior_mean: object = "input" if config.prior_mean == "stored" else "zero"
    prior_stdev: object = config.prior_stdev
    if any(p is not None for p in priors):
        base_mean = np.array(mln.weights) if config.prior_mean == "stored" else np.zeros(len(keys))
        prior_mean = np.array([p[0] if p else base_mean[i] for i, p in enumerate(priors)])
        prior_stdev = np.array([p[1] if p else default_stdev for p in priors])
    online = training in ("online", "osl")
    squares = None
    if online:  # AdaGrad's sums of squares, kept in the triplets from step to step
        squares = np.array(
            [(own[k].accumulator or 0.0) if k in own else 0.0 for k in keys], dtype=np.float64
        )
    curvature = curvature_of(strategy)
    matrix_prior = None
    if curvature == "full":
        given = default_stdev if prior_stdev is None else prior_stdev
        stdevs = np.broadcast_to(np.asarray(given, dtype=float), len(keys))
        matrix_prior = _prior_matrix(knowledge, group, keys, stdevs)
    result = learn_weights(
        mln,
        databases,
        method=method,
        query=query or names,
        prior_stdev=prior_stdev,
        prior_mean=prior_mean,
        max_iterations=config.online_passes if online else config.max_iterations,
        exact_max_atoms=config.exact_max_atoms,
        fixed=fixed,
        optimizer="adagrad" if online else None,
        learning_rate=config.online_rate if online else None,
        curvature=curvature,
        prior_precision=matrix_prior,
        accumulator=squares,
        l1_penalty=config.osl_l1 if training == "osl" else 0.0,
    )
    counts = evidence_counts(mln, databases, config.count_mode)
    precision = result.precision
    # Formulas on a predicate the step has no atom of were not learned: no new triplet.
    learned = [
        j
        for j, key in enumerate(keys)
        if key in own and not mln.hard[j] and not result.unobserved[j]
    ]
    accumulated = result.accumulator
    triplets = {
        keys[j]: Triplet(
            float(result.mln.weights[j]),
            float(counts[j]),
            None if precision is None else float(precision[j]),
            None if accumulated is None else float(accumulated[j]),
        )
        for j in learned
    }
    matrices: dict[int, PrecisionMatrix] = {}
    if result.precision_matrix is not None:
        for index in group:
            mine = knowledge.category(index).triplets
            rows = np.array([j for j in learned if keys[j] in mine], dtype=np.int64)
            matrices[index] = PrecisionMatrix(
                tuple(keys[j] for j in rows), result.precision_matrix[np.ix_(rows, rows)].copy()
            )
    return method, triplets, matrices


def _osl_step(
    knowledge: KnowledgeList,
    databases: Sequence[Database],
    config: LearnerConfig,
    strategy: Strategy,
) -> tuple[KnowledgeList, dict[FormulaKey, Triplet], dict[int, PrecisionMatrix], tuple[str, ...]]:
    """OSL (:mod:`mlncla.knowledge.osl`): new clauses from the wrong MAP atoms, then every
    category with a query predicate trained jointly by AdaGrad-FB with L1."""
    modes = step_modes(config.modes, knowledge.signature)
    wrong = mispredicted(
        knowledge, databases, config.query, config.exact_max_atoms, config.osl_margin
    )
    templates = new_clauses(
        knowledge,
        databases,
        wrong,
        modes,
        config.query,
        max_literals=config.osl_max_literals,
        max_paths=config.osl_max_paths,
        max_clauses=config.osl_max_clauses,
    )
    grown = knowledge.with_templates(templates, strategy) if templates else knowledge
    group = [c.index for c in grown.categories if _query_of(grown, [c.index], config)]
    _, trained, matrices = _train_categories(grown, group, databases, config, strategy, "osl")
    return grown, trained, matrices, tuple(format_formula(t.formula) for t in templates)


def _prior_matrix(
    knowledge: KnowledgeList,
    group: Sequence[int],
    keys: Sequence[FormulaKey],
    stdevs: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The full-matrix prior precision over the MLN's formulas: each category's stored
    block where it has one, the independent prior 1 / stdev^2 elsewhere."""
    matrix = np.diag(1.0 / stdevs**2)
    position = {key: j for j, key in enumerate(keys)}
    for index in group:
        stored = knowledge.category(index).precision_matrix
        if stored is None:
            continue
        rows = np.array([position.get(key, -1) for key in stored.keys], dtype=np.int64)
        present = rows >= 0
        rows = rows[present]
        matrix[np.ix_(rows, rows)] = stored.values[np.ix_(present, present)]
    return matrix
