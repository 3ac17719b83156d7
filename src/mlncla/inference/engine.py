"""The inference driver: ground, split into components, solve each, assemble the answer.

``method="auto"`` solves every component with at most ``exact_max_atoms`` unknown atoms
exactly by enumeration, a larger one exactly by variable elimination when no table of its
min-fill order exceeds ``exact_max_table`` entries (:mod:`mlncla.inference.dispatch`), and
the rest by Gibbs sampling if it has no hard and no near-deterministic factor
(|w| < ``NEAR_DETERMINISTIC_WEIGHT``), by MC-SAT otherwise. ``"exact"`` enumerates or
eliminates every component (an error if one fits neither); ``"mcsat"`` and ``"gibbs"``
sample every component (also the small ones) with one algorithm; ``"map"`` returns the most
probable state (exact argmax or max-product where they fit, MaxWalkSAT on the others).

Samplers run ``chains`` chains (seeds derived from ``seed``; ``samples`` kept in total) and
report Rao-Blackwellised marginals, their effective sample sizes and split-R-hat; a
component whose R-hat exceeds ``RHAT_LIMIT`` is named in ``Diagnostics.warnings`` (and
logged), followed by one summary line naming the worst; with ``strict`` it is a
:class:`~mlncla.errors.ConvergenceError` instead (:mod:`mlncla.inference.convergence`).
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
from mlncla.inference.algorithms import ALGORITHMS, LocalSolution, SamplerOptions
from mlncla.inference.assumptions import assumption_warnings
from mlncla.inference.chains import per_chain_samples
from mlncla.inference.convergence import Unconverged, check_convergence, convergence_warnings
from mlncla.inference.dispatch import solve_exact_part
from mlncla.inference.queries import resolve_query
from mlncla.inference.result import Diagnostics, InferenceResult
from mlncla.inference.subnetwork import select_components
from mlncla.model.evidence import Database, Evidence
from mlncla.model.mln import MLN
from mlncla.model.query import QueryAtom
from mlncla.numeric import unique_integers
from mlncla.options import Flag, InstanceOf, Integer, OneOf, resolve, validate

__all__ = ["InferenceOptions", "infer"]

METHODS = ("auto", "exact", "mcsat", "gibbs", "map")

# ``auto`` samples a component by Gibbs unless it has a hard factor or one with |w| at
# least this. A single-site Gibbs flip against a factor of weight w is taken with
# probability about e^-w: at |w| = 5 that is 1 in 150 sweeps, so a variable is still
# resampled several times within a default run of 1000 sweeps, and Gibbs (cheaper per
# sweep, and on weakly coupled models mixing better) is accurate; above it the chain
# can freeze, which is what MC-SAT's slice moves are for (Poon & Domingos 2006, sec. 5).
NEAR_DETERMINISTIC_WEIGHT = 5.0

logger = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class InferenceOptions:
    """Options of :func:`infer`, validated on construction.

    method
        ``auto`` (default), ``exact``, ``mcsat``, ``gibbs`` or ``map`` (see the module).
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

    n_all = len(components.variables)
    probability = np.full(n_all, np.nan)
    log_odds = np.full(n_all, np.nan)
    state = np.zeros(n_all, dtype=np.int8)
    n_eff = np.full(n_all, np.inf)
    rhat = np.full(n_all, np.nan)
    unsatisfied = unmet = proposed = accepted = sampled_failures = 0
    probability[exact.variables] = exact.marginals
    state[exact.variables] = exact.map_state
    with np.errstate(divide="ignore", invalid="ignore"):
        log_odds[exact.variables] = np.log(exact.marginals) - np.log1p(-exact.marginals)
    sampled = needed[~exact_mask]
    groups = _sampler_groups(options.method, network, components, sampled, w)
    given = resolved.given_warnings(network.evidence) + assumption_warnings(
        mln, evidence, query_atoms
    )
    for message in given:
        logger.info(message)
    warnings: list[str] = []
    unconverged: list[Unconverged] = []
    if options.method == "gibbs" and len(sampled):
        flagged = near_deterministic(network, components, w)
        warnings += gibbs_on_hard_warnings(
            network, components, sampled, flagged, w, NEAR_DETERMINISTIC_WEIGHT
        )
    # one progress bar over all groups: each group's count is offset by the ones before
    per_group = options.chains * (
        options.burn_in + per_chain_samples(options.samples, options.chains)
    )
    for k, (name, group) in enumerate(groups):
        local = select_components(network, components, group, w)
        sampler_options = SamplerOptions(
            samples=options.samples,
            burn_in=options.burn_in,
            seed=_group_seed(options.seed, k),
            chains=1 if name == "maxwalksat" else options.chains,
            keep_chain=False,
        )
        report = None
        if progress is not None:

            def report(done: int, _total: int, offset: int = k * per_group) -> None:
                progress(offset + done, len(groups) * per_group)

        result: LocalSolution = ALGORITHMS.get(name)(local, sampler_options, report)
        probability[local.variables] = result.marginals
        state[local.variables] = result.state
        n_eff[local.variables] = result.effective_samples
        if result.log_odds is not None:
            log_odds[local.variables] = result.log_odds
        unsatisfied += result.unsatisfied_hard
        unmet += result.failures
        proposed += result.moves[0]
        accepted += result.moves[1]
        if result.rhat is not None:
            rhat[local.variables] = result.rhat
            found = convergence_warnings(evidence, components, local, result, name)
            warnings += found[0]
            unconverged += found[1]
            sampled_failures += result.failures

    warnings += check_convergence(
        unconverged,
        sampled_failures,
        strict=options.strict,
        exact_max_table=options.exact_max_table,
        needed_table=exact.needed_table,
    )

    for message in warnings:
        logger.warning(message)
    is_map = options.method == "map"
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
        factors=network.factor_count,
        clauses=network.clause_count,
        literals=network.literal_count,
        samples=0
        if is_map or not len(sampled)
        else options.chains * per_chain_samples(options.samples, options.chains),
        burn_in=0 if is_map or not len(sampled) else options.burn_in,
        unsatisfied_hard=unsatisfied,
        effective_samples=n_eff[query_vars],
        chains=0 if is_map or not len(sampled) else options.chains,
        samplers={name: len(group) for name, group in groups},
        rhat=rhat[query_vars],
        warnings=tuple(given + warnings),
        unmet_requirements=unmet,
        moves_proposed=proposed,
        moves_accepted=accepted,
    )
    return InferenceResult(
        index=index,
        atoms=query_atoms,
        probabilities=state[query_vars].astype(np.float64) if is_map else probability[query_vars],
        state=state[query_vars] if is_map else None,
        exact=np.isinf(n_eff[query_vars]),
        diagnostics=diagnostics,
        network=network,
        components=components,
        weights=w,
        log_odds=None if is_map else log_odds[query_vars],
        variable_probabilities=None if is_map else probability,
    )


def near_deterministic(
    network: GroundNetwork, components: Components, w: NDArray[np.float64]
) -> NDArray[np.bool_]:
    """Per component: has it a hard factor, or one over several atoms with |w| >=
    NEAR_DETERMINISTIC_WEIGHT? A heavy factor on one atom (merged unit clauses: a person
    with four smoking friends gets 4 x 2.2 on Smokes) is only a strong field on that
    atom, which a Gibbs update samples exactly; it is couplings that freeze a chain."""
    literals = np.diff(network.clause_literal_ptr[network.factor_clause_ptr])
    heavy = np.abs(network.factor_weights(w)) >= NEAR_DETERMINISTIC_WEIGHT
    flagged = network.factor_hard | (heavy & (literals > 1))
    owner = components.component_of_factor
    out = np.zeros(components.count, dtype=bool)
    out[owner[flagged & (owner >= 0)]] = True
    return out


def _sampler_groups(
    method: str,
    network: GroundNetwork,
    components: Components,
    sampled: NDArray[np.int64],
    w: NDArray[np.float64],
) -> list[tuple[str, NDArray[np.int64]]]:
    """Which algorithm solves which of the sampled components."""
    if not len(sampled):
        return []
    if method == "map":
        return [("maxwalksat", sampled)]
    if method in ("gibbs", "mcsat"):
        return [(method, sampled)]
    if method == "exact":
        return [("mcsat", sampled)]
    hard = near_deterministic(network, components, w)[sampled]
    groups = [("gibbs", sampled[~hard]), ("mcsat", sampled[hard])]
    return [(name, group) for name, group in groups if len(group)]


def _group_seed(seed: int | None, k: int) -> int | None:
    if seed is None:
        return None
    return int(np.random.SeedSequence([seed, k]).generate_state(1, dtype=np.uint64)[0] >> 1)
