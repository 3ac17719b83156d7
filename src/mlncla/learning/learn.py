"""``learn_weights``: generative (pseudo-likelihood) and discriminative weight learning.

The count structures are built once per call; the optimizer then only evaluates pure
functions of the weights. The returned MLN has the learned weights; hard formulas stay
hard, fixed formulas keep theirs.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mlncla.errors import EvidenceError, MlnclaError, guard_memory
from mlncla.learning.data import training_worlds
from mlncla.learning.objective import Objective, Penalized
from mlncla.learning.optimizers import OPTIMIZERS, OptimizerOptions
from mlncla.learning.options import PRIOR_MEANS, LearningOptions
from mlncla.learning.pll import PseudoLikelihood
from mlncla.learning.threads import blas_threads
from mlncla.logic.analysis import predicates as formula_predicates
from mlncla.logic.formula import Atom, Variable
from mlncla.model.evidence import Database
from mlncla.model.inputs import database_list
from mlncla.model.mln import MLN, unit_template
from mlncla.model.signature import Domain, Signature
from mlncla.model.typing import undeclared_predicate
from mlncla.options import OptionError, resolve, sequence
from mlncla.syntax.printer import format_formula

__all__ = [
    "PRIOR_MEANS",
    "LearnedWeight",
    "LearningOptions",
    "LearningResult",
    "add_unit_clauses",
    "learn_weights",
]


@dataclass(frozen=True, slots=True)
class LearnedWeight:
    """One row of :meth:`LearningResult.weights_table`: a ground formula's text (with its ``+``
    constants filled in), the index of its template in the MLN, the binding of the ``+``
    variables, and its learned weight."""

    formula: str  # with the '+' constants filled in
    template: int
    binding: tuple[tuple[str, str], ...]
    weight: float


@dataclass(frozen=True, eq=False)
class LearningResult:
    """The outcome of :func:`learn_weights`.

    Attributes
    ----------
    mln
        The MLN with the learned weights.
    method, optimizer
        The learning method and the optimizer that ran.
    trace
        The penalized objective after every iteration.
    converged, iterations
        Whether the optimizer met its stopping rule, and after how many iterations.
    gradient_norm
        The largest absolute gradient of the penalized objective at the end.
    wall_time
        Seconds spent learning.
    unobserved
        Per formula, True when it was not learned because it mentions a predicate without
        training atoms.
    precision, precision_matrix
        With ``LearningOptions.curvature``: the Hessian of the negative log posterior at the
        learned weights, its diagonal per formula (NaN where not learned) and, with
        ``"full"``, the whole matrix (0 in the rows and columns of formulas not learned).
    accumulator
        With ``adagrad``: each formula's sum of squared gradients at the end (NaN where not
        learned).
    """

    mln: MLN
    method: str
    optimizer: str
    trace: list[float] = field(default_factory=list)  # penalized objective per iteration
    converged: bool = False
    iterations: int = 0
    gradient_norm: float = float("inf")
    wall_time: float = 0.0
    # per formula: not learned, because it mentions a predicate without training atoms
    unobserved: tuple[bool, ...] = ()
    # with ``LearningOptions.curvature``: the Hessian of the negative log posterior at the
    # learned weights, its diagonal per formula (NaN where not learned) and, with "full",
    # the whole matrix (rows and columns of the formulas not learned are 0)
    precision: NDArray[np.float64] | None = None
    precision_matrix: NDArray[np.float64] | None = None
    # adagrad: each formula's sum of squared gradients at the end (NaN where not learned)
    accumulator: NDArray[np.float64] | None = None

    def weights_table(self) -> list[LearnedWeight]:
        """Every formula with its learned weight and the '+' constants it was expanded with."""
        return [
            LearnedWeight(format_formula(f.formula), f.template, f.binding, float(w))
            for f, w in zip(self.mln.formulas, self.mln.weights, strict=True)
        ]


def _model_signature(learned: MLN, given: MLN) -> Signature:
    """The learned MLN's signature without the training objects: domains that '+'
    templates expand over keep every constant (their formulas exist now), other domains go
    back to the given model's constants, so inference grounds only its own evidence."""
    plus = {dict(t.variable_domains)[v] for t in learned.templates for v in t.plus_variables}
    domains = []
    for d in learned.signature.domains:
        if d.name in plus:
            domains.append(d)
        elif given.signature.has_domain(d.name):
            domains.append(given.signature.domain(d.name))
        else:
            domains.append(Domain(d.name, (), d.declared, d.span))
    return Signature(tuple(domains), learned.signature.predicates)


def add_unit_clauses(mln: MLN, predicates: Iterable[str] | None = None) -> MLN:
    """Add an unweighted unit clause ``P(x1, ..., xn)`` per predicate lacking one."""
    wanted = (
        list(predicates) if predicates is not None else [p.name for p in mln.signature.predicates]
    )
    existing = {
        t.formula.predicate
        for t in mln.templates
        if isinstance(t.formula, Atom) and all(isinstance(a, Variable) for a in t.formula.args)
    }
    templates = list(mln.templates)
    for name in wanted:
        if name in existing:
            continue
        templates.append(unit_template(mln.signature.predicate(name)))
    learned = MLN(mln.signature, templates, mln.formulas, mln.weights, mln.hard)
    return learned.with_signature(mln.signature)


def _unobserved_formulas(mln: MLN, observed: set[str]) -> NDArray[np.bool_]:
    """Per formula: does it mention a predicate with no atom in the training data?"""
    open_templates = [not set(formula_predicates(t.formula)) <= observed for t in mln.templates]
    return np.array([open_templates[f.template] for f in mln.formulas], dtype=bool)


def _per_formula(name: str, value: float | str | tuple[float, ...], n: int) -> NDArray[np.float64]:
    """A number for every formula from one number or one per formula."""
    values = np.asarray(value, dtype=np.float64)
    if values.ndim == 1 and len(values) != n:
        raise OptionError(
            f"LearningOptions.{name} has {len(values)} values, the model has {n} formulas",
            hint="give one number, or one per formula (after '+' expansion)",
        )
    per_formula: NDArray[np.float64] = np.broadcast_to(values, (n,)).copy()
    return per_formula


@guard_memory(
    "weight learning",
    "learn from smaller worlds (split the training data, --multiple-databases), or lower "
    "--max-ground-atoms (max_ground_atoms=...) so that the limit refuses it up front",
)
def learn_weights(
    mln: MLN,
    databases: Sequence[Database],
    *,
    query: Iterable[str] = (),
    options: LearningOptions | None = None,
    fixed: Iterable[int] = (),
    prior_precision: ArrayLike | None = None,
    accumulator: ArrayLike | None = None,
    progress: Callable[[int, float], None] | None = None,
    **overrides: Any,
) -> LearningResult:
    """Learn the weights of ``mln`` from fully observed training databases.

    A predicate with no atom at all in the training databases is *open* (unknown), as in
    Alchemy, not all false: the formulas that mention it are not learned (they keep their
    input weights, the MAP of a prior without data) and take no part in the objective.

    Parameters
    ----------
    query
        The predicates to predict (discriminative; generative: the predicates whose
        pseudo-likelihood is maximised, all if none).
    options
        A :class:`LearningOptions` (method, optimizer, prior, ...; default: its defaults).
    **overrides
        Options given by name instead (``method="generative"``), applied over ``options``.
    fixed
        Formula indices whose weights are not learned.
    prior_precision
        A symmetric positive definite matrix over all formulas: the prior on the learned
        weights is N(prior_mean, prior_precision^-1) (its rows and columns of the formulas
        not learned are ignored) instead of the independent N(mean, stdev^2).
    accumulator
        ``adagrad``: each formula's sum of squared gradients to start from (an online
        learner's, kept from its earlier steps; entries of formulas not learned are
        ignored); the result's ``accumulator`` is the sum at the end. None: zeros.
    progress
        Called as ``progress(iteration, objective)``.

    Raises
    ------
    OptionError
        A bad option (name or value).
    MlnclaError
        Bad training data, or (discriminative) no query predicate.
    EvidenceError
        The training data holds no atom of any query predicate, or unknown atoms.
    GroundingLimitError
        A training world would have more than ``max_ground_atoms`` ground atoms.
    OutOfMemoryError
        The machine ran out of memory all the same.

    Examples
    --------
    >>> from mlncla.syntax import parse_database, parse_mln
    >>> mln = parse_mln("p = {A, B, C, D}\\nSmokes(p)\\n0 Smokes(x)")
    >>> db = parse_database("Smokes(A)\\nSmokes(B)\\nSmokes(C)")
    >>> result = learn_weights(mln, [db], method="generative")
    >>> round(float(result.mln.weights[0]), 3), result.converged
    (1.098, True)
    """
    started = time.perf_counter()
    options = resolve(LearningOptions, options, overrides)
    databases = database_list(databases)
    query = sequence(query, "query", of="predicate names")
    with blas_threads(options.blas_threads):
        return _learn(
            mln, databases, query, options, fixed, prior_precision, accumulator, progress, started
        )


def _learn(
    mln: MLN,
    databases: Sequence[Database],
    query: Iterable[str],
    options: LearningOptions,
    fixed: Iterable[int],
    prior_precision: ArrayLike | None,
    accumulator: ArrayLike | None,
    progress: Callable[[int, float], None] | None,
    started: float,
) -> LearningResult:
    method = options.method
    query = list(dict.fromkeys(query))
    for name in query:
        if not mln.signature.has_predicate(name):
            raise undeclared_predicate(name, mln.signature, None)
    if method == "discriminative" and not query:
        raise MlnclaError(
            "discriminative learning needs query predicates",
            hint="pass query=['Pred', ...] (the predicates to predict), or use generative",
        )
    observed = {lit.predicate for db in databases for lit in db.literals}
    optimizer = options.resolved_optimizer
    optimize = OPTIMIZERS.get(optimizer)
    if options.add_units:
        mln = add_unit_clauses(
            mln, [p.name for p in mln.signature.predicates if p.name in observed]
        )
    worlds = training_worlds(
        mln, databases, separate=options.separate_databases, max_atoms=options.max_ground_atoms
    )
    if query and not observed & set(query):
        raise EvidenceError(
            f"the training databases hold no atom of the query predicate(s) {', '.join(query)}",
            hint="add their true (and, where not closed world, false) atoms to the training data",
        )
    given = mln.with_signature(worlds[0].signature)
    unobserved = _unobserved_formulas(given, observed)
    # Open predicates: their formulas must not see them as all false, so they are switched
    # off (weight 0, soft) while the others are learned, and get their weights back after.
    expanded = MLN(
        given.signature,
        given.templates,
        given.formulas,
        np.where(unobserved, 0.0, given.weights),
        given.hard & ~unobserved,
    )
    objective: Objective
    if method == "discriminative":
        # Imported here: the conditional likelihood needs the inference layer (numba),
        # which generative learning does without (about 100 MB less).
        from mlncla.learning.cll import conditional_likelihood

        objective = conditional_likelihood(
            expanded,
            worlds,
            query,
            exact_max_atoms=options.exact_max_atoms,
            samples=options.samples,
            seed=options.seed,
        )
    else:
        objective = PseudoLikelihood.from_worlds(
            expanded, worlds, predicates=query or None, **options.pll_keywords
        ).merged()
    if optimizer == "lbfgs" and np.isnan(objective.value_and_gradient(expanded.weights)[0]):
        raise MlnclaError(
            "lbfgs needs objective values, which sampled (MC-SAT) components do not give",
            hint="use optimizer='pscg', 'newton' or 'perceptron', or raise exact_max_atoms",
        )
    n = len(expanded)
    initial = np.array(expanded.weights if options.warm_start else np.zeros(n), dtype=np.float64)
    free_mask = ~expanded.hard.copy()
    fixed_list = list(fixed)
    if any(not 0 <= i < n for i in fixed_list):
        raise MlnclaError(f"fixed formula indices must be in 0..{n - 1}")
    free_mask[fixed_list] = False
    free_mask[unobserved] = False
    free = np.flatnonzero(free_mask).astype(np.int64)
    stdev = _per_formula("prior_stdev", options.resolved_prior_stdev, n)
    prior_mean = options.prior_mean
    if prior_mean == "zero":
        mean = np.zeros(n)
    elif prior_mean == "input":
        mean = np.array(given.weights, dtype=np.float64)
    else:
        mean = _per_formula("prior_mean", prior_mean, n)
    matrix = None
    if prior_precision is not None:
        given_matrix = np.asarray(prior_precision, dtype=np.float64)
        if given_matrix.shape != (n, n):
            raise MlnclaError(
                f"prior_precision must be a {n} x {n} matrix (one row and column per "
                f"formula), got shape {given_matrix.shape}"
            )
        matrix = given_matrix[np.ix_(free, free)]
    problem = Penalized(objective, initial, free, mean, stdev, matrix)
    rate = {} if options.learning_rate is None else {"learning_rate": options.learning_rate}
    squares = None
    if accumulator is not None:
        given_squares = np.asarray(accumulator, dtype=np.float64)
        if given_squares.shape != (n,) or not np.all(given_squares[free] >= 0):
            raise MlnclaError(
                f"accumulator must hold {n} sums of squares (one per formula, >= 0), got "
                f"shape {given_squares.shape}"
            )
        squares = given_squares[free]
    stopping = OptimizerOptions(
        max_iterations=options.max_iterations,
        gradient_tolerance=options.gradient_tolerance,
        accumulator=squares,
        l1=options.l1_penalty,
        **rate,
    )
    found = optimize(problem, initial[free], stopping, progress)
    final_squares = None
    if found.accumulator is not None:
        final_squares = np.full(n, np.nan)
        final_squares[free] = found.accumulator
    weights = np.where(unobserved, given.weights, problem.expand(found.x))
    precision, precision_matrix = _precision(problem, found.x, n, options.curvature)
    learned = MLN(
        given.signature, given.templates, given.formulas, weights, given.hard, weights_given=True
    )
    return LearningResult(
        mln=learned.with_signature(_model_signature(learned, mln)),
        method=method,
        optimizer=optimizer,
        trace=found.trace,
        converged=found.converged,
        iterations=found.iterations,
        gradient_norm=found.gradient_norm,
        wall_time=time.perf_counter() - started,
        unobserved=tuple(bool(u) for u in unobserved),
        precision=precision,
        precision_matrix=precision_matrix,
        accumulator=final_squares,
    )


def _precision(
    problem: Penalized, x: NDArray[np.float64], n: int, curvature: str
) -> tuple[NDArray[np.float64] | None, NDArray[np.float64] | None]:
    """The negative Hessian of the penalized objective at ``x``, per formula (Laplace)."""
    if curvature == "none":
        return None, None
    diagonal = np.full(n, np.nan)
    diagonal[problem.free] = -problem.hessian_diagonal(x)
    if curvature == "diagonal":
        return diagonal, None
    matrix = np.zeros((n, n))
    matrix[np.ix_(problem.free, problem.free)] = -problem.hessian_matrix(x)
    return diagonal, matrix
