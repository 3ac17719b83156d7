"""Discriminative structure learning: ``+`` templates scored by held-out conditional likelihood.

As discriminative structure learners do (Biba et al.'s ILS-DSL, Huynh & Mooney's
mode-directed search), a candidate is scored by the conditional log-likelihood (CLL) of the
query predicates given the evidence, not by the pseudo-likelihood::

    model <- the given MLN + a unit template per query predicate (P(x, +c)); weights fitted
    beam  <- empty
    repeat (at most max_clauses templates, max_iterations rounds, max_scored candidates):
        candidates <- the beam and the refinements of the model's clauses and of the beam
                      with exactly one query literal, positive (the head), every other
                      literal an evidence predicate (the body)
        screen each: held-out CLL gain with only its own weights learned, the rest fixed
        score the estimated_best best: held-out CLL over k folds, every weight re-learned
        gain <- held-out CLL gain - penalty * literals
        stop unless the best gain is > 0; add it; beam <- the beam_size best
    final weights: the weight learner's exact discriminative CLL (learn_weights)

A candidate is a clause *family*: its slots are ``+`` variables, so ``!IsA(o, +c) v
HasAffordance(o, +a)`` is one template of 330 formulas, added (and scored) as a whole, each
formula with its own weight. With one query literal per clause and the query atoms unknown
at test time, every query atom is its own component given the evidence, and

    CLL(w) = sum_l log P(y_l | x) = - sum_l softplus(Delta_l . w)

exactly, with Delta the flip-delta rows of the query atoms (``structure.columns``): the
pseudo-likelihood's rows of the query atoms with weight 1. Clauses with two query literals
(``HasAffordance => HasAffordance``) are never proposed: their PLL gain comes from seeing
the other query atom's true value, which a query never has.

Against over-fitting, the score is held out: the query atoms are split into ``folds``
groups by their first argument (on the affordance data: by object, so a fold is a set of
training objects), shuffled with ``seed``; a candidate's score is the sum over folds of the
CLL of the fold's atoms under weights learned on the other folds, with the discriminative
prior N(0, 2^2). A template is added only if it raises that score by more than the
per-literal penalty (0.01 nats per literal by default: it only breaks near-ties, which
noise-free data produce).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import hstack

from mlncla.learning import learn_weights
from mlncla.learning.data import training_worlds
from mlncla.learning.learn import add_unit_clauses
from mlncla.logic import analysis
from mlncla.model.evidence import Database, Evidence
from mlncla.model.mln import MLN, FormulaTemplate
from mlncla.numeric import softplus
from mlncla.structure.candidates import Language, refinements
from mlncla.structure.clauses import Clause
from mlncla.structure.columns import ColumnCache
from mlncla.structure.held_out import Folds, fit_free, newton
from mlncla.structure.learn import (
    LearnedClause,
    StructureResult,
    add_constant_units,
    constant_domains,
    searched_and_scored,
)
from mlncla.structure.options import StructureError, StructureOptions
from mlncla.structure.scoring import PllState
from mlncla.syntax.printer import format_formula

__all__ = ["learn_discriminative"]

# Newton steps of a screening fit: two give the ranking (the first is the score test's
# quadratic step); the candidates kept are then fitted to convergence.
_SCREEN_STEPS = 2

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class _Scored:
    clause: Clause  # the family (template), canonical
    columns: NDArray[np.int64]  # its members with a non-empty column
    gain: float  # held-out CLL gain, net of the length penalty
    value: float  # the held-out CLL with it
    fold_weights: tuple[NDArray[np.float64], ...]  # per fold, the model's and its weights


def learn_discriminative(
    mln: MLN,
    databases: Sequence[Database],
    predicates: Sequence[str] | None,
    query: Sequence[str] | None,
    options: StructureOptions,
    separate: bool,
    progress: Callable[[int, float], None] | None,
) -> StructureResult:
    """:func:`~mlncla.structure.learn_structure` with ``discriminative=True``."""
    started = time.perf_counter()
    if not query:
        raise StructureError(
            "discriminative structure learning needs query predicates",
            hint="pass query=['Pred', ...] (learn-structure -q Pred): the predicates to predict",
        )
    searched, scored = searched_and_scored(mln, predicates, query)
    base, covered = mln, set[str]()
    if options.constant_units:
        base, covered = add_constant_units(mln, scored, constant_domains(mln, options))
    base = add_unit_clauses(base, [name for name in scored if name not in covered])
    learned, added, summary = _search(
        base, databases, searched, scored, options, separate, progress
    )
    first = len(learned.templates) - len(added)
    clauses = []
    for k, (clause, gain) in enumerate(added):
        weights = learned.weights[[f.template == first + k for f in learned.formulas]]
        largest = float(weights[np.argmax(np.abs(weights))]) if len(weights) else 0.0
        text = format_formula(learned.templates[first + k].formula)
        clauses.append(LearnedClause(text, len(clause), gain, largest, len(weights)))
    trace = summary.pop("trace")
    return StructureResult(
        mln=learned,
        clauses=tuple(clauses),
        pruned=(),
        initial_score=trace[0],
        score=trace[-1],
        trace=tuple(trace),
        iterations=int(summary["iterations"]),
        candidates=int(summary["screened"]),
        evaluations=int(summary["evaluated"]),
        groundings=int(summary["groundings"]),
        options=options,
        wall_time=time.perf_counter() - started,
    )


def _search(
    base: MLN,
    databases: Sequence[Database],
    searched: tuple[str, ...],
    scored: tuple[str, ...],
    options: StructureOptions,
    separate: bool,
    progress: Callable[[int, float], None] | None,
) -> tuple[MLN, list[tuple[Clause, float]], dict[str, Any]]:
    """The search above, from ``base`` (the MLN with the query predicates' unit templates).

    Returns the learned MLN, the added templates with their held-out gains, and counts.
    """
    query = set(scored)
    for template in base.templates:
        heads = sum(1 for atom in analysis.atoms(template.formula) if atom.predicate in query)
        if heads > 1:
            raise StructureError(
                f"formula '{format_formula(template.formula)}' has {heads} literals of query "
                "predicates: "
                "discriminative structure learning scores each query atom given the evidence "
                "alone, which such a formula does not allow",
                hint="remove the formula, or use the generative (pseudo-likelihood) search",
            )
    worlds = training_worlds(base, databases, separate=separate)
    expanded = base.with_signature(worlds[0].signature)
    mentions = np.array(
        [bool(query & set(analysis.predicates(t.formula))) for t in expanded.templates], dtype=bool
    )
    free = ~expanded.hard & mentions[[f.template for f in expanded.formulas]]
    state, layout = PllState.from_worlds(
        expanded, worlds, scored, free=free, weighting="none", stdev=options.resolved_prior_stdev
    )
    state = _refit(state)
    fold_of_row = _fold_of_row(worlds, layout.row_of_atom, scored, options)
    folds = Folds(state, fold_of_row, options.folds)
    language = Language(
        signature=worlds[0].signature,
        predicates=searched,
        max_variables=options.max_variables,
        max_literals=options.max_literals,
        constant_domains=constant_domains(base, options),
    )
    cache = ColumnCache(worlds, layout)
    known = {c.canonical() for t in expanded.templates if (c := Clause.from_formula(t.formula))}
    model = list(known)  # the model's clauses: refined every round
    beam: list[Clause] = []
    added: list[tuple[Clause, float]] = []
    counts = {"iterations": 0, "screened": 0, "evaluated": 0}
    score = folds.value
    trace = [score]
    while options.max_clauses is None or len(added) < options.max_clauses:
        if counts["iterations"] >= options.max_iterations:
            break
        if options.max_scored is not None and counts["screened"] >= options.max_scored:
            log.info("structure search stopped by its budget (%d candidates)", options.max_scored)
            break
        counts["iterations"] += 1
        families = _candidates(model, beam, language, query, known, cache, options)
        zs = folds.z
        screened = sorted(
            ((_screen(folds, zs, cache, ids), clause, ids) for clause, ids in families),
            key=lambda s: -s[0],
        )
        counts["screened"] += len(screened)
        best: list[_Scored] = []
        for _, clause, ids in screened[: options.estimated_best]:
            matrix = hstack([state.delta, cache.matrix(ids)], format="csc")
            starts = [np.append(w, np.zeros(len(ids))) for w in folds.weights]
            value, fitted = folds.held_out(matrix, starts)
            counts["evaluated"] += 1
            gain = value - folds.value - options.penalty * len(clause)
            best.append(_Scored(clause, ids, gain, value, fitted))
        best.sort(key=lambda s: -s.gain)
        for b in best:
            log.debug("held-out gain %.4g: %s", b.gain, b.clause.format(language.signature))
        if not best or best[0].gain <= 0:
            break
        chosen = best[0]
        rows, values = _stack(cache, chosen.columns)
        state = _refit(state.with_columns(rows, values, len(chosen.columns)))
        folds.state, folds.weights = state, chosen.fold_weights
        folds.value = chosen.value
        known.add(chosen.clause)
        model.append(chosen.clause)
        added.append((chosen.clause, chosen.gain))
        beam = [s.clause for s in best[: options.beam_size] if s.gain > 0]
        score += chosen.gain
        trace.append(score)
        text = chosen.clause.format(language.signature)
        log.info("added %s (held-out gain %.4g)", text, chosen.gain)
        if progress is not None:
            progress(len(added), score)
    learned = _assemble(base, [c for c, _ in added], language)
    relearned = learn_weights(
        learned,
        databases,
        method="discriminative",
        query=scored,
        prior_stdev=options.resolved_prior_stdev,
        separate_databases=separate,
    ).mln
    return relearned, added, {**counts, "trace": trace, "groundings": cache.grounded}


def _fold_of_row(
    worlds: Sequence[Evidence],
    row_of_atom: Sequence[NDArray[np.int64]],
    scored: Sequence[str],
    options: StructureOptions,
) -> NDArray[np.int64]:
    """Each query row's fold: rows are grouped by world and first argument (an object)."""
    keys: list[tuple[int, str, int]] = []
    rows: list[int] = []
    for w, (world, mapping) in enumerate(zip(worlds, row_of_atom, strict=True)):
        index = world.index
        for name in scored:
            span = index.span_of(name)
            shape = index.shapes[name]
            per_first = int(np.prod(shape[1:])) if len(shape) > 1 else 1
            first = world.signature.predicate(name).domains[0] if shape else ""
            for atom in range(span.start, span.stop):
                if mapping[atom] >= 0:
                    keys.append((w, first, (atom - span.start) // per_first if shape else 0))
                    rows.append(int(mapping[atom]))
    groups = sorted(set(keys))
    if len(groups) < options.folds:
        raise StructureError(
            f"held-out scoring needs at least {options.folds} groups of query atoms "
            f"(by their first argument), the training data has {len(groups)}",
            hint=f"lower folds (now {options.folds}) or add training examples",
        )
    order = np.random.default_rng(options.seed).permutation(len(groups))
    fold_of_group = {groups[g]: k % options.folds for k, g in enumerate(order)}
    fold = np.zeros(len(rows), dtype=np.int64)
    fold[rows] = [fold_of_group[k] for k in keys]
    return fold


def _candidates(
    model: Sequence[Clause],
    beam: Sequence[Clause],
    language: Language,
    query: set[str],
    known: set[Clause],
    cache: ColumnCache,
    options: StructureOptions,
) -> list[tuple[Clause, NDArray[np.int64]]]:
    """The beam and the mode-directed refinements of the model's clauses and of the beam,
    smallest families first, within the budget."""
    found = dict.fromkeys(
        [*beam, *(f for clause in [*model, *beam] for f in refinements(clause, language))]
    )
    families = sorted(
        (
            f
            for f in found
            if f not in known
            and [lit.positive for lit in f.literals if lit.predicate in query] == [True]
        ),
        key=lambda f: (f.family_size(language.signature), repr(f)),
    )
    budget = options.max_candidates
    chosen = []
    for family in families:
        size = family.family_size(language.signature)
        if size > budget or cache.groundings(family) > options.max_groundings:
            continue
        ids = cache.family(family)
        ids = ids[[len(cache.column(int(i))[0]) > 0 for i in ids]]
        if len(ids):
            budget -= size
            chosen.append((family, ids))
    return chosen


def _screen(
    folds: Folds, zs: Sequence[NDArray[np.float64]], cache: ColumnCache, ids: NDArray[np.int64]
) -> float:
    """Held-out CLL gain of a family with only its own weights learned (two Newton steps),
    fold by fold (the model's weights fixed at each fold's): cheap, and as wary of
    over-fitting as the score itself (a training-set screen prefers large families that
    fit noise)."""
    matrix = cache.matrix(ids)  # CSC: its indices are rows
    rows = np.unique(matrix.indices)
    block = matrix[rows].tocsr()
    weight = folds.state.atom_weight[rows]
    fold_of_row = folds.fold_of_row[rows]
    gain = 0.0
    for fold, z in enumerate(zs):
        train, held = fold_of_row != fold, fold_of_row == fold
        offset = z[rows]
        v, _ = newton(
            block[train],
            weight[train],
            offset[train],
            np.zeros(len(ids)),
            folds.state.stdev,
            max_steps=_SCREEN_STEPS,
        )
        after = offset[held] + block[held] @ v
        gain += float(np.dot(weight[held], softplus(offset[held]) - softplus(after)))
    return gain


def _refit(state: PllState) -> PllState:
    """Every free weight fitted on all the training query atoms."""
    weights = fit_free(state.delta, state.atom_weight, state.weights, state.free, state.stdev)
    return PllState(state.delta, state.atom_weight, weights, state.free, state.stdev)


def _stack(
    cache: ColumnCache, columns: NDArray[np.int64]
) -> tuple[list[NDArray[np.int64]], list[NDArray[np.float64]]]:
    parts = [cache.column(int(c)) for c in columns]
    return [p[0] for p in parts], [p[1] for p in parts]


def _assemble(base: MLN, clauses: Sequence[Clause], language: Language) -> MLN:
    """``base`` (over its own signature, without the training constants) with the added
    families as ``+`` templates, their weights to be learned."""
    templates = list(base.templates)
    for clause in clauses:
        formula, variable_domains = clause.to_formula(language.signature)
        templates.append(FormulaTemplate(formula, None, False, variable_domains))
    grown = MLN.from_templates(base.signature, templates)
    weights = np.zeros(len(grown))
    weights[: len(base)] = base.weights
    return grown.with_weights(weights)
