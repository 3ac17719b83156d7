"""The inference driver: ground, split into components, solve each, assemble the answer.

``method="auto"`` solves every component with at most ``exact_max_atoms`` unknown atoms
exactly (enumeration) and the rest with MC-SAT; ``"exact"``, ``"mcsat"`` and ``"gibbs"`` use
one algorithm for every component; ``"map"`` returns the most probable state (exact
argmax on small components, MaxWalkSAT on the others).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mlncla.errors import HardConstraintError, InferenceError
from mlncla.grounding import GroundingOptions, GroundNetwork, find_components, ground
from mlncla.inference.algorithms import ALGORITHMS, LocalSolution, SamplerOptions
from mlncla.inference.exact import solve_exact
from mlncla.inference.result import Diagnostics, InferenceResult
from mlncla.inference.subnetwork import LocalNetwork, select_components
from mlncla.model.evidence import Database, Evidence
from mlncla.model.mln import MLN
from mlncla.model.typing import undeclared_predicate
from mlncla.syntax.printer import format_formula

__all__ = ["InferenceOptions", "infer"]

METHODS = ("auto", "exact", "mcsat", "gibbs", "map")


@dataclass(frozen=True, kw_only=True)
class InferenceOptions:
    """Options of :func:`infer` (see there)."""

    method: str = "auto"
    exact_max_atoms: int = 20
    samples: int = 1000
    burn_in: int = 100
    seed: int | None = None
    grounding: GroundingOptions | None = None

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            ALGORITHMS.get(self.method)  # raises with the valid names
        if not 0 <= self.exact_max_atoms <= 30:
            raise InferenceError(
                f"exact_max_atoms must be in 0..30, got {self.exact_max_atoms}",
                hint="2^30 worlds is the most enumeration can handle",
            )
        if self.samples < 1 or self.burn_in < 0:
            raise InferenceError(
                f"samples must be >= 1 and burn_in >= 0 (got {self.samples}, {self.burn_in})"
            )


def _evidence_for(
    mln: MLN, evidence: Evidence | Sequence[Database], query: frozenset[str]
) -> Evidence:
    if isinstance(evidence, Evidence):
        if query <= evidence.query:
            return evidence
        return Evidence.from_databases(
            mln.signature,
            evidence.databases,
            query=query | evidence.query,
            closed_world=evidence.closed_world - query,
        )
    return Evidence.from_databases(mln.signature, list(evidence), query=query)


def infer(
    mln: MLN,
    evidence: Evidence | Sequence[Database] = (),
    *,
    query: Iterable[str],
    method: str = "auto",
    exact_max_atoms: int = 20,
    samples: int = 1000,
    burn_in: int = 100,
    seed: int | None = None,
    weights: NDArray[np.float64] | None = None,
    grounding: GroundingOptions | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> InferenceResult:
    """Marginal probabilities (or the MAP state) of the query predicates' unknown atoms.

    Parameters
    ----------
    mln
        The model; ``weights`` overrides its weights without rebuilding it.
    evidence
        An :class:`Evidence`, or databases to build one from.
    query
        Query predicate names (open world).
    method
        ``auto`` (default), ``exact``, ``mcsat``, ``gibbs`` or ``map``.
    exact_max_atoms
        Components with at most this many unknown atoms are enumerated (``auto``, ``map``).
    samples, burn_in, seed
        For sampling; the same seed gives identical output.
    progress
        Called as ``progress(done, total)`` while sampling.

    Raises
    ------
    HardConstraintError
        Evidence violates a hard formula, or the hard formulas cannot hold together.
    InferenceError
        Bad options or query.

    Examples
    --------
    >>> from mlncla.syntax import parse_mln
    >>> mln = parse_mln("c = {C1}\\nHeads(c)\\n1 Heads(x)")
    >>> round(infer(mln, query=["Heads"]).probability("Heads(C1)"), 4)
    0.7311
    """
    options = InferenceOptions(
        method=method,
        exact_max_atoms=exact_max_atoms,
        samples=samples,
        burn_in=burn_in,
        seed=seed,
        grounding=grounding,
    )
    started = time.perf_counter()
    query_set = frozenset(query)
    if not query_set:
        raise InferenceError("no query predicates given", hint="pass query=['Pred', ...]")
    for name in sorted(query_set):
        if not mln.signature.has_predicate(name):
            raise undeclared_predicate(name, mln.signature, None)
    evidence = _evidence_for(mln, evidence, query_set)
    network = ground(mln, evidence, options.grounding)
    components = find_components(network)
    w = network.mln.weights if weights is None else np.asarray(weights, dtype=np.float64)
    if w.shape != network.mln.weights.shape:
        raise InferenceError(f"expected {len(network.mln.weights)} weights, got {w.shape}")

    index = evidence.index
    query_atoms = np.concatenate(
        [
            np.arange(index.span_of(n).start, index.span_of(n).stop)
            for n in sorted(query_set, key=lambda n: index.offsets[n])
        ]
    ).astype(np.int64)
    query_atoms = query_atoms[network.evidence[query_atoms] == -1]
    query_vars = components.variable_of_atom[query_atoms]
    needed = np.unique(components.component_of_variable[query_vars])
    sizes = components.sizes[needed]
    if options.method in ("auto", "map"):
        exact_mask = sizes <= options.exact_max_atoms
    elif options.method == "exact":
        if np.any(sizes > options.exact_max_atoms):
            raise InferenceError(
                f"a component has {int(sizes.max())} unknown atoms, too many to enumerate "
                f"(exact_max_atoms={options.exact_max_atoms})",
                hint="use method='auto' or 'mcsat', or raise exact_max_atoms (at most 30)",
            )
        exact_mask = np.ones(len(needed), dtype=bool)
    else:
        exact_mask = np.zeros(len(needed), dtype=bool)

    probability = np.full(len(components.variables), np.nan)
    state = np.zeros(len(components.variables), dtype=np.int8)
    n_eff = np.full(len(components.variables), np.inf)
    unsatisfied = 0
    if exact_mask.any():
        local = select_components(network, components, needed[exact_mask], w)
        solution = solve_exact(local)
        if not solution.feasible.all():
            raise _infeasible(network, local, solution.feasible)
        probability[local.variables] = solution.marginals
        state[local.variables] = solution.map_state
    sampled = needed[~exact_mask]
    if len(sampled):
        local = select_components(network, components, sampled, w)
        name = (
            "maxwalksat"
            if options.method == "map"
            else ("mcsat" if options.method in ("auto", "exact") else options.method)
        )
        algorithm = ALGORITHMS.get(name)
        sampler_options = SamplerOptions(
            samples=options.samples, burn_in=options.burn_in, seed=options.seed
        )
        result: LocalSolution = algorithm(local, sampler_options, progress)
        probability[local.variables] = result.marginals
        state[local.variables] = result.state
        n_eff[local.variables] = result.effective_samples
        unsatisfied = result.unsatisfied_hard

    is_map = options.method == "map"
    diagnostics = Diagnostics(
        method=options.method,
        wall_time=time.perf_counter() - started,
        components=len(needed),
        largest_component=int(sizes.max()) if len(sizes) else 0,
        exact_components=int(exact_mask.sum()),
        sampled_components=int((~exact_mask).sum()),
        factors=network.factor_count,
        clauses=network.clause_count,
        literals=network.literal_count,
        samples=0 if is_map or not len(sampled) else options.samples,
        burn_in=0 if is_map or not len(sampled) else options.burn_in,
        unsatisfied_hard=unsatisfied,
        effective_samples=n_eff[query_vars],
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
    )


def _infeasible(
    network: GroundNetwork, local: LocalNetwork, feasible: NDArray[np.bool_]
) -> HardConstraintError:
    bad = np.flatnonzero(~feasible)
    factors = local.factors[np.isin(local.factor_component, bad) & local.factor_hard]
    formulas = sorted({int(network.factor_formula[f]) for f in factors})
    shown = ", ".join(f"'{format_formula(network.mln.formulas[i].formula)}'" for i in formulas[:3])
    return HardConstraintError(
        f"the hard formulas cannot all be true given the evidence ({shown})",
        hint="check the hard formulas and exactly-one blocks against the evidence",
    )
