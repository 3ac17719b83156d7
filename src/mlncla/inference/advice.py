"""Warnings about a method asked for by name on components it is known to get wrong.

Single-site Gibbs sampling never takes a flip that breaks a hard clause, and takes one
against a coupling of weight w with probability about e^-|w|. On a component joined by
hard clauses (or couplings with |w| >= ``NEAR_DETERMINISTIC_WEIGHT``) the chain then stays
in the region of its start, and every chain of a run can agree on the same wrong answer,
so convergence diagnostics do not see it (a 28-person smokers chain with hard formulas
gave ``Smokes(PAA) 1`` where the exact marginal is 4.1e-6, with no convergence
warning). ``auto`` sends such components to MC-SAT, whose slice moves cross those
barriers (Poon & Domingos 2006); when ``gibbs`` is forced, the answer comes with a
warning naming the component.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from mlncla.grounding import Components, GroundNetwork

__all__ = ["gibbs_on_hard_warnings"]


def gibbs_on_hard_warnings(
    network: GroundNetwork,
    components: Components,
    sampled: NDArray[np.int64],
    flagged: NDArray[np.bool_],
    weights: NDArray[np.float64],
    threshold: float,
) -> list[str]:
    """One message for the sampled components that ``flagged`` marks as hard or
    near-deterministic (by component id): their number, the largest one's size, an atom
    of one of its hard or heavy factors, and the methods to use instead.

    Examples
    --------
    >>> from mlncla.grounding import find_components, ground
    >>> from mlncla.model import Evidence
    >>> from mlncla.syntax import parse_mln
    >>> mln = parse_mln("p = {A, B}\\nS(p)\\nS(x) => S(y).")
    >>> network = ground(mln, Evidence.from_databases(mln.signature, [], query=["S"]))
    >>> components = find_components(network)
    >>> sampled = np.arange(components.count)
    >>> flagged = np.ones(components.count, dtype=bool)
    >>> print(gibbs_on_hard_warnings(network, components, sampled, flagged, mln.weights, 5)[0])
    ... # doctest: +ELLIPSIS
    gibbs: a component of 2 atoms has hard clauses (e.g. at S(A)); ...
    """
    hit = sampled[flagged[sampled]]
    if not len(hit):
        return []
    largest = int(hit[np.argmax(components.sizes[hit])])
    size = int(components.sizes[largest])
    in_largest = components.component_of_factor == largest
    hard = network.factor_hard & in_largest
    # as the dispatcher's test: a heavy factor on one atom is only a field Gibbs samples
    coupling = np.diff(network.clause_literal_ptr[network.factor_clause_ptr]) > 1
    heavy = (np.abs(network.factor_weights(weights)) >= threshold) & coupling & in_largest
    factor = int(np.flatnonzero(hard if hard.any() else heavy)[0])
    atom = int(network.literal_atom[network.clause_literal_ptr[network.factor_clause_ptr[factor]]])
    what = "hard clauses" if hard.any() else f"couplings with |w| >= {threshold:g}"
    where = f"(e.g. at {network.index.format_atom(atom)})"
    if len(hit) == 1:
        head = f"gibbs: a component of {size} atoms has {what} {where}"
    else:
        head = (
            f"gibbs: {len(hit)} components have hard clauses or couplings with |w| >= "
            f"{threshold:g}; the largest, of {size} atoms, has {what} {where}"
        )
    return [
        f"{head}; single-site Gibbs can stay stuck there and report wrong marginals that "
        "its convergence check does not see: use --method mcsat or auto (method='mcsat' "
        "or 'auto'), which sample such components by MC-SAT"
    ]
