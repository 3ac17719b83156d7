"""``learn_structure``: add clauses to an MLN by Kok & Domingos' (2005) beam search.

::

    MLN <- the given MLN + unit clauses of the scored predicates; learn its weights
    repeat (at most max_clauses times)
        best <- beam search from the MLN's clauses and the unit clauses (structure.search)
        stop if best is empty, else add its first clause with its re-learned weights
    prune: remove each added clause whose removal does not lower the score
    re-learn every weight; drop added clauses with |weight| < min_weight

    score = WPLL(w) - |w|^2 / (2 sigma^2) - penalty * (literals of the added clauses)

with Alchemy's pseudo-log-likelihood (each predicate's atoms weighted equally) and prior.
Every candidate is scored by appending its Delta column to the weight learner's count
matrix (``structure.columns``, ``structure.scoring``): the MLN is grounded once, each
candidate clause once, and a clause is added with the weights its score was computed
with (its own and its neighbours', re-learned; the others warm).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mlncla.learning.data import training_worlds
from mlncla.learning.learn import add_unit_clauses
from mlncla.logic import analysis
from mlncla.model.evidence import Database
from mlncla.model.inputs import database_list
from mlncla.model.mln import MLN, FormulaTemplate, MLNFormula
from mlncla.model.signature import Signature
from mlncla.model.typing import undeclared_predicate
from mlncla.options import resolve, sequence
from mlncla.structure.candidates import Language, unit_clauses
from mlncla.structure.clauses import Clause, ClauseLiteral, ClauseTerm, Slot, Var
from mlncla.structure.columns import ColumnCache
from mlncla.structure.options import StructureError, StructureOptions
from mlncla.structure.scoring import PllState
from mlncla.structure.search import BeamSearch

__all__ = ["LearnedClause", "StructureResult", "learn_structure"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class LearnedClause:
    """A clause the search added: its text, length, score gain when added, final weight
    (for a ``+`` template, the largest in magnitude of its ``formulas`` weights)."""

    formula: str
    literals: int
    gain: float
    weight: float
    formulas: int = 1


@dataclass(frozen=True, eq=False)
class StructureResult:
    """The learned MLN (the given formulas, the unit clauses, then the added clauses, all
    with learned weights) and what the search did."""

    mln: MLN
    clauses: tuple[LearnedClause, ...]  # added and kept, in the order they were added
    pruned: tuple[str, ...]  # added, then removed by pruning
    initial_score: float
    score: float
    trace: tuple[float, ...]  # the score initially and after every change
    iterations: int  # beam searches run
    candidates: int  # candidate clauses screened (with repetitions across searches)
    evaluations: int  # candidates re-scored with their neighbours' weights
    groundings: int  # clause families grounded
    options: StructureOptions
    wall_time: float


@dataclass(frozen=True, slots=True)
class _Added:
    clause: Clause
    gain: float


def learn_structure(
    mln: MLN,
    databases: Sequence[Database],
    *,
    predicates: Sequence[str] | None = None,
    query: Sequence[str] | None = None,
    options: StructureOptions | None = None,
    separate_databases: bool = False,
    progress: Callable[[int, float], None] | None = None,
    **overrides: Any,
) -> StructureResult:
    """Learn clauses (and all weights) of ``mln`` from fully observed training databases.

    Parameters
    ----------
    predicates
        Restrict the search to these predicates: candidate clauses use only them
        (default: every predicate).
    query
        The predicates whose atoms the pseudo-likelihood scores (Alchemy's ``-ne``, the
        non-evidence predicates; default: ``predicates``); they get unit clauses.
        Formulas that mention none of them keep their weights. With
        ``discriminative=True`` (required there): the predicates to predict, whose
        held-out conditional likelihood given the rest scores ``+``-template candidates
        (``structure.discriminative``).
    options
        A :class:`~mlncla.structure.options.StructureOptions` (Alchemy's defaults).
    **overrides
        Options given by name instead (``beam_size=3``), applied over ``options``.
    separate_databases
        Treat each database as its own world (Alchemy's ``-multipleDatabases``).
    progress
        Called as ``progress(clauses_added, score)`` after every clause added.

    Raises
    ------
    OptionError
        A bad option (name or value).
    StructureError
        No predicate to learn; discriminative: no query predicate, a formula with two
        query literals, or fewer groups of query atoms than folds.
    UndeclaredPredicateError
        A name in ``predicates`` is not declared.
    EvidenceError
        The training data is not fully observed.

    Examples
    --------
    >>> from mlncla.syntax import parse_database, parse_mln
    >>> people = {"Anna": (1, 1), "Bob": (1, 1), "Chris": (1, 1), "Dan": (1, 0),
    ...           "Eve": (0, 0), "Fay": (0, 1), "Gus": (0, 0), "Hal": (0, 0)}
    >>> text = "".join(f"{'' if s else '!'}Smokes({p})\\n{'' if c else '!'}Cancer({p})\\n"
    ...                for p, (s, c) in people.items())
    >>> mln = parse_mln("Smokes(person)\\nCancer(person)")
    >>> result = learn_structure(mln, [parse_database(text)])
    >>> [(c.formula, round(c.weight, 2)) for c in result.clauses]
    [('!Smokes(p) v Cancer(p)', 2.19)]
    """
    started = time.perf_counter()
    options = resolve(StructureOptions, options, overrides)
    databases = database_list(databases)
    if predicates is not None:
        predicates = sequence(predicates, "predicates", of="predicate names")
    if query is not None:
        query = sequence(query, "query", of="predicate names")
    if options.discriminative:
        # Imported here: it builds on this module's helpers and results.
        from mlncla.structure.discriminative import learn_discriminative

        return learn_discriminative(
            mln, databases, predicates, query, options, separate_databases, progress
        )
    setup = _setup(mln, databases, predicates, query, options, separate_databases)
    state, search, seeds = setup.state, setup.search, list(setup.seeds)
    signature, n_base = setup.language.signature, len(setup.expanded)
    initial_score = score = state.value
    trace = [score]
    added: list[_Added] = []
    iterations = 0
    while options.max_clauses is None or len(added) < options.max_clauses:
        if options.max_scored is not None and search.screened >= options.max_scored:
            log.info("structure search stopped by its budget (%d candidates)", options.max_scored)
            break
        iterations += 1
        best = search.best_clauses(state, seeds)
        if not best:
            break
        chosen = best[0]
        state = state.add(*search.cache.column(chosen.column), chosen.change)
        added.append(_Added(chosen.clause, chosen.gain))
        search.exclude(chosen.clause)
        seeds.append(chosen.clause)
        score += chosen.gain
        trace.append(score)
        log.info(
            "added %s (gain %.4g, weight %.4g)",
            chosen.clause.format(signature),
            chosen.gain,
            chosen.weight,
        )
        if progress is not None:
            progress(len(added), score)

    pruned: list[str] = []
    if options.prune:
        state = _prune(state, added, n_base, options, pruned, trace, signature)
    # The search re-learned weights locally; the result has every weight re-learned.
    fitted = state.fit()
    trace.append(trace[-1] + fitted.value - state.value)
    state = fitted
    small = [i for i, w in enumerate(state.weights[n_base:]) if abs(w) < options.min_weight]
    for i in reversed(small):
        change = state.relearn_without(n_base + i)
        state = state.remove(n_base + i, change)
        trace.append(trace[-1] + change.gain + options.penalty * len(added[i].clause))
        pruned.append(added[i].clause.format(signature))
        del added[i]
    score = trace[-1]

    expanded = setup.expanded
    learned = _assemble(expanded, [a.clause for a in added], state.weights, signature)
    return StructureResult(
        mln=learned,
        clauses=tuple(
            LearnedClause(a.clause.format(signature), len(a.clause), a.gain, float(w))
            for a, w in zip(added, state.weights[n_base:], strict=True)
        ),
        pruned=tuple(pruned),
        initial_score=initial_score,
        score=score,
        trace=tuple(trace),
        iterations=iterations,
        candidates=search.screened,
        evaluations=search.evaluated,
        groundings=search.cache.grounded,
        options=options,
        wall_time=time.perf_counter() - started,
    )


@dataclass(frozen=True, eq=False)
class _Setup:
    expanded: MLN  # the MLN with its unit clauses, against the worlds' signature
    state: PllState  # its weights learned
    language: Language
    search: BeamSearch
    seeds: tuple[Clause, ...]


def _setup(
    mln: MLN,
    databases: Sequence[Database],
    predicates: Sequence[str] | None,
    query: Sequence[str] | None,
    options: StructureOptions,
    separate: bool,
) -> _Setup:
    searched, scored = searched_and_scored(mln, predicates, query)
    domains = constant_domains(mln, options)
    base, covered = mln, set[str]()
    if options.constant_units:
        base, covered = add_constant_units(mln, scored, domains)
    # A predicate's constant units sum to its plain unit clause: only one of the two.
    base = add_unit_clauses(base, [name for name in scored if name not in covered])
    worlds = training_worlds(base, databases, separate=separate)
    expanded = base.with_signature(worlds[0].signature)
    wanted = set(scored)
    mentions = np.array(
        [bool(wanted & set(analysis.predicates(t.formula))) for t in expanded.templates], dtype=bool
    )
    # Formulas without a scored predicate have empty Delta columns: they keep their weights.
    free = ~expanded.hard & mentions[[f.template for f in expanded.formulas]]
    state, layout = PllState.from_worlds(
        expanded,
        worlds,
        scored,
        free=free,
        weighting=options.pll_weighting,
        stdev=options.resolved_prior_stdev,
    )
    language = Language(
        signature=worlds[0].signature,
        predicates=searched,
        max_variables=options.max_variables,
        max_literals=options.max_literals,
        constant_domains=domains,
    )
    known = {c.canonical() for f in expanded.formulas if (c := Clause.from_formula(f.formula))}
    search = BeamSearch(language, ColumnCache(worlds, layout), options, known, scored=wanted)
    mln_clauses = [
        c.canonical()
        for t in expanded.templates
        if (c := Clause.from_formula(t.formula)) is not None
        and all(lit.predicate in set(searched) for lit in c.literals)
    ]
    seeds = tuple(dict.fromkeys([*mln_clauses, *unit_clauses(language)]))
    return _Setup(expanded, state.fit(), language, search, seeds)


def _prune(
    state: PllState,
    added: list[_Added],
    n_base: int,
    options: StructureOptions,
    pruned: list[str],
    trace: list[float],
    signature: Signature,
) -> PllState:
    """Remove, in order, each added clause whose removal does not lower the score."""
    position = 0
    while position < len(added):
        clause = added[position].clause
        change = state.relearn_without(n_base + position)
        net = change.gain + options.penalty * len(clause)
        if net >= 0:
            state = state.remove(n_base + position, change)
            trace.append(trace[-1] + net)
            pruned.append(clause.format(signature))
            del added[position]
        else:
            position += 1
    return state


def searched_and_scored(
    mln: MLN, predicates: Sequence[str] | None, query: Sequence[str] | None
) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The predicates clauses are built from and those whose atoms are scored."""
    searched = _modelled(mln, predicates)
    scored = searched if query is None else _modelled(mln, query)
    outside = [name for name in scored if name not in searched]
    if outside:
        raise StructureError(
            f"query predicate '{outside[0]}' is not among the predicates searched "
            f"({', '.join(searched)})",
            hint="add it to predicates=[...], or leave predicates unset",
        )
    return searched, scored


def constant_domains(mln: MLN, options: StructureOptions) -> frozenset[str]:
    """The declared domains whose constants clauses may name (through slots)."""
    return frozenset(
        d.name
        for d in mln.signature.domains
        if options.constants and d.declared and 0 < len(d) <= options.max_domain_constants
    )


def _modelled(mln: MLN, predicates: Sequence[str] | None) -> tuple[str, ...]:
    if predicates is None:
        names = tuple(p.name for p in mln.signature.predicates)
    else:
        names = tuple(dict.fromkeys(predicates))
        for name in names:
            if not mln.signature.has_predicate(name):
                raise undeclared_predicate(name, mln.signature, None)
    if not names:
        raise StructureError(
            "structure learning needs at least one predicate",
            hint="declare predicates in the model, or pass predicates=['Pred', ...]",
        )
    return names


def add_constant_units(
    mln: MLN, predicates: Sequence[str], domains: frozenset[str]
) -> tuple[MLN, set[str]]:
    """``P(x, +c)``: a unit clause per constant of each argument whose constants may
    appear in clauses (predicates whose arguments all have such domains are skipped);
    also returns the predicates that have one."""
    existing = {
        c.canonical() for t in mln.templates if (c := Clause.from_formula(t.formula)) is not None
    }
    templates = list(mln.templates)
    covered = set()
    for name in predicates:
        decl = mln.signature.predicate(name)
        slots = [d in domains for d in decl.domains]
        if not any(slots) or all(slots):
            continue
        covered.add(name)
        args: tuple[ClauseTerm, ...] = tuple(
            Slot(i) if slot else Var(i) for i, slot in enumerate(slots)
        )
        unit = Clause((ClauseLiteral(True, name, args),)).canonical()
        if unit in existing:
            continue
        formula, variable_domains = unit.to_formula(mln.signature)
        templates.append(FormulaTemplate(formula, None, False, variable_domains))
    grown = MLN(mln.signature, templates, mln.formulas, mln.weights, mln.hard)
    return grown.with_signature(mln.signature), covered


def _assemble(
    expanded: MLN, clauses: Sequence[Clause], weights: np.ndarray, signature: Signature
) -> MLN:
    templates = list(expanded.templates)
    formulas = list(expanded.formulas)
    for clause in clauses:
        formula, variable_domains = clause.to_formula(signature)
        formulas.append(MLNFormula(formula, len(templates)))
        templates.append(FormulaTemplate(formula, 0.0, False, variable_domains))
    hard = np.concatenate((expanded.hard, np.zeros(len(clauses), dtype=bool)))
    return MLN(expanded.signature, templates, formulas, np.zeros(len(formulas)), hard).with_weights(
        weights
    )
