"""The inference driver: ground, split into components, solve each, assemble the answer.

``method="auto"`` solves every component with at most ``exact_max_atoms`` unknown atoms
exactly by enumeration, a larger one exactly by variable elimination when no table of its
min-fill order exceeds ``exact_max_table`` entries (:mod:`mlncla.inference.dispatch`), and
samples the rest (:mod:`mlncla.inference.sampling`): by Gibbs sampling if it has no hard
and no near-deterministic coupling (|w| < ``NEAR_DETERMINISTIC_WEIGHT``), by MC-SAT if it
has hard factors, by parallel tempering if its soft couplings are near-deterministic or
if the Gibbs or MC-SAT chains disagree. ``"exact"`` enumerates or eliminates every
component (an error if one fits neither); ``"mcsat"``, ``"gibbs"`` and ``"tempering"``
sample every component (also the small ones) with one algorithm; ``"map"`` returns the
most probable state (exact argmax or max-product where they fit, MaxWalkSAT on the others).

Samplers run ``chains`` chains (seeds derived from ``seed``; ``samples`` kept in total) and
report Rao-Blackwellised marginals, their effective sample sizes and split-R-hat; a
component whose R-hat exceeds ``RHAT_LIMIT`` is named in ``Diagnostics.warnings`` (and
logged), followed by one summary line naming the worst; with ``strict`` it is a
:class:`~mlncla.errors.ConvergenceError` instead (:mod:`mlncla.inference.convergence`).
A soft formula without a weight is an error unless ``unweighted_as_zero``
(:mod:`mlncla.inference.unweighted`).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mlncla.errors import InferenceError, guard_memory
from mlncla.grounding import (
    Components,
    GroundingOptions,
    GroundNetwork,
    find_components,
    ground,
)
from mlncla.inference.advice import gibbs_on_hard_warnings
from mlncla.inference.algorithms import LocalSolution, SamplerOptions
from mlncla.inference.assumptions import assumption_warnings
from mlncla.inference.chains import per_chain_samples
from mlncla.inference.convergence import check_convergence
from mlncla.inference.dispatch import solve_exact_part
from mlncla.inference.queries import resolve_query
from mlncla.inference.result import Diagnostics, InferenceResult
from mlncla.inference.sampling import (
    NEAR_DETERMINISTIC_WEIGHT,
    SampledPart,
    near_deterministic,
    sampler_groups,
    solve_sampled,
)
from mlncla.inference.unweighted import check_weighted
from mlncla.model.evidence import Database, Evidence
from mlncla.model.mln import MLN
from mlncla.model.query import QueryAtom
from mlncla.numeric import unique_integers
from mlncla.options import Flag, InstanceOf, Integer, OneOf, resolve, validate

__all__ = ["NEAR_DETERMINISTIC_WEIGHT", "InferenceOptions", "infer"]

METHODS = ("auto", "exact", "mcsat", "gibbs", "tempering", "map")

logger = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class InferenceOptions:
    """Options of :func:`infer`, validated on construction.

    method
        ``auto`` (default), ``exact``, ``mcsat``, ``gibbs``, ``tempering`` or ``map`` (see
        the module).
    exact_max_atoms
        Components with at most this many unknown atoms are enumerated (``auto``, ``map``).
    exact_max_table
        Larger components are eliminated exactly when no table of their elimination order
        has more entries than this (default 2^22, 32 MiB of float64; 0: never eliminate).
    samples, burn_in, seed
        For sampling: ``samples`` kept in total over the chains, ``burn_in`` per chain;
        the same seed gives identical output.
    chains
        Independent chains per sampled group of components (split-R-hat needs two or
        more; 4 by default).
    grounding
        :class:`~mlncla.grounding.GroundingOptions` (default: identical clauses of
        different formulas merged, as Alchemy).
    strict
        A sampled component that has not converged is a
        :class:`~mlncla.errors.ConvergenceError` instead of a warning.
    unweighted_as_zero
        Infer with weight 0 for soft formulas written without a weight (by default they
        are an :class:`~mlncla.inference.unweighted.UnweightedFormulaError`, as in Alchemy).

    >>> InferenceOptions(method="mcsat", samples=500).samples
    500
    """

    method: str = "auto"
    exact_max_atoms: int = 20
    exact_max_table: int = 1 << 22
    samples: int = 1000
    burn_in: int = 100
    seed: int | None = None
    chains: int = 4
    grounding: GroundingOptions | None = None
    strict: bool = False
    unweighted_as_zero: bool = False

    def __post_init__(self) -> None:
        validate(
            self,
            method=OneOf(*METHODS),
            exact_max_atoms=Integer(low=0, high=30),  # 2^30 worlds at most
            exact_max_table=Integer(low=0, high=1 << 32),  # 32 GiB of float64 at most
            samples=Integer(low=1),
            burn_in=Integer(low=0),
            seed=Integer(optional=True),
            chains=Integer(low=1, high=64),
            grounding=InstanceOf(GroundingOptions, optional=True),
            strict=Flag(),
            unweighted_as_zero=Flag(),
        )


@guard_memory(
    "inference",
    "ground less: add evidence, lower --max-ground-literals / --max-ground-atoms "
    "(GroundingOptions(max_literals=..., max_atoms=...)) so that the limits refuse it up "
    "front, or query fewer predicates",
)
def infer(
    mln: MLN,
    evidence: Evidence | Sequence[Database] = (),
    *,
    query: Iterable[str | QueryAtom],
    options: InferenceOptions | None = None,
    weights: NDArray[np.float64] | None = None,
    progress: Callable[[int, int], None] | None = None,
    **overrides: Any,
) -> InferenceResult:
    """Marginal probabilities (or the MAP state) of the queried unknown atoms.

    Parameters
    ----------
    mln
        The model; ``weights`` overrides its weights without rebuilding it.
    evidence
        An :class:`Evidence`, or databases to build one from.
    query
        Query predicates (``"Smokes"``, open world), ground atoms (``"Smokes(Bob)"``) or
        patterns (``"Friends(Anna,x)"``), as Alchemy's ``-q``; see
        :mod:`mlncla.inference.queries` for the world assumptions.
    options
        An :class:`InferenceOptions` (default: its defaults).
    **overrides
        Options given by name instead (``samples=500``), applied over ``options``.
    progress
        Called as ``progress(done, total)`` while sampling.

    Raises
    ------
    HardConstraintError
        Evidence violates a hard formula, or the hard formulas cannot hold together.
    GroundingLimitError
        The atom table or the ground network would exceed the grounding options' limits.
    OutOfMemoryError
        The machine ran out of memory all the same.
    OptionError
        A bad option (name or value).
    InferenceError
        A bad query or weights.
    ConvergenceError
        With ``strict``: a sampled component has not converged.
    UnweightedFormulaError
        A soft formula has no weight (and neither ``weights`` nor ``unweighted_as_zero``
        is given).
    MlnSyntaxError, UndeclaredPredicateError, ArityError, DomainError
        A query is malformed or does not fit the model.

    Examples
    --------
    >>> from mlncla.syntax import parse_mln
    >>> mln = parse_mln("c = {C1}\\nHeads(c)\\n1 Heads(x)")
    >>> round(infer(mln, query=["Heads"]).probability("Heads(C1)"), 4)
    0.7311
    >>> infer(mln, query=["Heads(C1)"]).marginals() == infer(mln, query=["Heads"]).marginals()
    True
    """
    options = resolve(InferenceOptions, options, overrides)
    started = time.perf_counter()
    if weights is None and not options.unweighted_as_zero:
        check_weighted(mln)
    # Identical ground clauses of different formulas are merged (weights summed), as
    # Alchemy does: the same distribution with fewer factors.
    grounding = options.grounding or GroundingOptions(merge_formulas=True)
    resolved = resolve_query(mln, evidence, query, max_atoms=grounding.max_atoms)
    evidence = resolved.evidence
    network = ground(mln, evidence, grounding)
    components = find_components(network)
    w = network.mln.weights if weights is None else np.asarray(weights, dtype=np.float64)
    if w.shape != network.mln.weights.shape:
        raise InferenceError(f"expected {len(network.mln.weights)} weights, got {w.shape}")

    index = evidence.index
    query_atoms = resolved.atoms[network.evidence[resolved.atoms] == -1]
    query_vars = components.variable_of(query_atoms)
    needed = unique_integers(components.component_of_variable[query_vars])
    sizes = components.sizes[needed]
    exact = solve_exact_part(
        network,
        components,
        needed,
        w,
        method=options.method,
        exact_max_atoms=options.exact_max_atoms,
        exact_max_table=options.exact_max_table,
    )
    exact_mask = exact.solved
    answers = _Answers(len(components.variables))
    answers.add_exact(exact.variables, exact.marginals, exact.map_state)
    sampled = needed[~exact_mask]
    given = resolved.given_warnings(network.evidence) + assumption_warnings(
        mln, evidence, query_atoms
    )
    for message in given:
        logger.info(message)
    part, warnings = _sample(options, network, components, evidence, sampled, w, progress)
    for variables, result in zip(part.variables, part.solutions, strict=True):
        answers.add_sampled(variables, result)
    warnings += part.warnings
    warnings += check_convergence(
        part.unconverged,
        part.failures,
        strict=options.strict,
        exact_max_table=options.exact_max_table,
        needed_table=exact.needed_table,
        tempered=part.tempered > 0,
    )

    for message in warnings:
        logger.warning(message)
    is_map = options.method == "map"
    probability, state = answers.probability, answers.state
    diagnostics = Diagnostics(
        method=options.method,
        wall_time=time.perf_counter() - started,
        components=len(needed),
        largest_component=int(sizes.max()) if len(sizes) else 0,
        exact_components=int(exact_mask.sum()),
        enumerated_components=exact.enumerated,
        eliminated_components=exact.eliminated,
        largest_table=exact.largest_table,
        treewidth=exact.treewidth,
        needed_table=exact.needed_table,
        solvers=exact.reasons,
        sampled_components=int((~exact_mask).sum()),
        **part.tempering_diagnostics(),
        factors=network.factor_count,
        clauses=network.clause_count,
        literals=network.literal_count,
        samples=0
        if is_map or not len(sampled)
        else options.chains * per_chain_samples(options.samples, options.chains),
        burn_in=0 if is_map or not len(sampled) else options.burn_in,
        unsatisfied_hard=answers.unsatisfied,
        effective_samples=answers.n_eff[query_vars],
        chains=0 if is_map or not len(sampled) else options.chains,
        samplers=part.samplers,
        rhat=answers.rhat[query_vars],
        warnings=tuple(given + warnings),
        unmet_requirements=answers.unmet,
        moves_proposed=answers.proposed,
        moves_accepted=answers.accepted,
    )
    return InferenceResult(
        index=index,
        atoms=query_atoms,
        probabilities=state[query_vars].astype(np.float64) if is_map else probability[query_vars],
        state=state[query_vars] if is_map else None,
        exact=np.isinf(answers.n_eff[query_vars]),
        diagnostics=diagnostics,
        network=network,
        components=components,
        weights=w,
        log_odds=None if is_map else answers.log_odds[query_vars],
        variable_probabilities=None if is_map else probability,
    )


def _sample(
    options: InferenceOptions,
    network: GroundNetwork,
    components: Components,
    evidence: Evidence,
    sampled: NDArray[np.int64],
    w: NDArray[np.float64],
    progress: Callable[[int, int], None] | None,
) -> tuple[SampledPart, list[str]]:
    """The components left by the exact solvers, by the samplers ``options.method``
    chooses (:mod:`mlncla.inference.sampling`), and the warnings about them."""
    warnings = []
    if options.method == "gibbs" and len(sampled):
        flagged = np.logical_or(*near_deterministic(network, components, w))
        warnings += gibbs_on_hard_warnings(
            network, components, sampled, flagged, w, NEAR_DETERMINISTIC_WEIGHT
        )
    sampler_options = SamplerOptions(
        samples=options.samples,
        burn_in=options.burn_in,
        seed=options.seed,
        chains=options.chains,
        keep_chain=False,
    )
    part = solve_sampled(
        network,
        components,
        evidence,
        sampler_groups(options.method, network, components, sampled, w),
        w,
        sampler_options,
        auto=options.method == "auto",
        progress=progress,
    )
    return part, warnings


class _Answers:
    """Per unknown atom of the solved components: marginal, log-odds, state, n_eff, R-hat."""

    def __init__(self, n: int) -> None:
        self.probability = np.full(n, np.nan)
        self.log_odds = np.full(n, np.nan)
        self.state = np.zeros(n, dtype=np.int8)
        self.n_eff = np.full(n, np.inf)
        self.rhat = np.full(n, np.nan)
        self.unsatisfied = self.unmet = self.proposed = self.accepted = 0

    def add_exact(
        self,
        variables: NDArray[np.int64],
        marginals: NDArray[np.float64],
        map_state: NDArray[np.int8],
    ) -> None:
        self.probability[variables] = marginals
        self.state[variables] = map_state
        with np.errstate(divide="ignore", invalid="ignore"):
            self.log_odds[variables] = np.log(marginals) - np.log1p(-marginals)

    def add_sampled(self, variables: NDArray[np.int64], result: LocalSolution) -> None:
        self.probability[variables] = result.marginals
        self.state[variables] = result.state
        self.n_eff[variables] = result.effective_samples
        if result.log_odds is not None:
            self.log_odds[variables] = result.log_odds
        if result.rhat is not None:
            self.rhat[variables] = result.rhat
        self.unsatisfied += result.unsatisfied_hard
        self.unmet += result.failures
        self.proposed += result.moves[0]
        self.accepted += result.moves[1]
