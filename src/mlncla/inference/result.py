"""What inference returns: per-atom answers, the diagnostics, and Alchemy's .result text."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from mlncla.errors import NotQueriedError
from mlncla.grounding.components import Components
from mlncla.grounding.network import GroundNetwork
from mlncla.model.atom_index import AtomIndex
from mlncla.model.inputs import canonical_atom

__all__ = ["Diagnostics", "InferenceResult", "not_a_query_atom"]


def not_a_query_atom(atom: str, names: list[str]) -> NotQueriedError:
    """The error for an atom a result does not hold, naming ones of the same predicate."""
    close = [n for n in names if n.split("(")[0] == atom.split("(")[0]][:3]
    return NotQueriedError(
        f"'{atom}' is not a query atom of this result",
        hint=f"e.g. {', '.join(close)}" if close else "check the query predicates",
    )


@dataclass(frozen=True, kw_only=True)
class Diagnostics:
    """How the answer was obtained.

    ``effective_samples`` holds, per query atom, the effective sample size of its sampled
    marginal (``inf`` for atoms solved exactly) and ``rhat`` its split-R-hat over the
    chains (``nan`` for atoms solved exactly). ``samplers`` maps each algorithm used on
    sampled components to how many components it solved. ``warnings`` names components
    that have not converged. ``unsatisfied_hard`` counts hard ground formulas false in the
    final (or MAP) state of sampled components; ``unmet_requirements`` the MC-SAT
    iterations whose slice could not keep all its requirements (each such iteration
    keeps the previous world); ``moves_proposed`` and ``moves_accepted`` count
    SampleSAT's Metropolis-Hastings moves (their ratio is its acceptance rate).

    ``exact_components`` is ``enumerated_components`` (at most ``exact_max_atoms``
    unknown atoms) plus ``eliminated_components`` (variable elimination within
    ``exact_max_table``); ``largest_table`` (entries) and ``treewidth`` are the largest
    over eliminated components (0 and -1 if none), ``needed_table`` the least table a
    component left to sampling would have needed (0 if none), and ``solvers`` says in one
    line per solver which components it took and why.

    ``tempered_components`` were sampled by parallel tempering (``retempered_components``
    of them after a Gibbs or MC-SAT run whose chains disagreed, ``whole_ladder_components``
    again with the whole ladder after the short one's chains disagreed,
    ``lengthened_components`` again, longer, after the whole ladder's disagreed);
    ``temperatures`` is the most levels a ladder had, ``swap_acceptance`` the lowest
    exchange rate between two adjacent levels while sampling (None if nothing was
    tempered).
    """

    method: str
    wall_time: float
    components: int
    largest_component: int
    exact_components: int
    sampled_components: int
    factors: int
    clauses: int
    literals: int
    samples: int = 0
    burn_in: int = 0
    unsatisfied_hard: int = 0
    effective_samples: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    chains: int = 0
    samplers: dict[str, int] = field(default_factory=dict)
    rhat: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    warnings: tuple[str, ...] = ()
    unmet_requirements: int = 0
    moves_proposed: int = 0
    moves_accepted: int = 0
    enumerated_components: int = 0
    eliminated_components: int = 0
    largest_table: int = 0
    treewidth: int = -1
    needed_table: int = 0
    solvers: tuple[str, ...] = ()
    tempered_components: int = 0
    retempered_components: int = 0
    whole_ladder_components: int = 0
    lengthened_components: int = 0
    temperatures: int = 0
    swap_acceptance: float | None = None

    @property
    def acceptance(self) -> float | None:
        """The fraction of SampleSAT moves accepted (None: MC-SAT did not run)."""
        return self.moves_accepted / self.moves_proposed if self.moves_proposed else None

    def __repr__(self) -> str:
        sampled = f", {self.samples:,} samples x {self.chains} chains" if self.samples else ""
        return (
            f"Diagnostics(method {self.method}, {self.components:,} components "
            f"({self.exact_components:,} exact){sampled}, {self.factors:,} factors, "
            f"{len(self.warnings)} warnings)"
        )

    def to_json(self) -> dict[str, object]:
        """A JSON-ready summary (per-atom arrays as their extremes)."""
        finite_rhat = self.rhat[np.isfinite(self.rhat)]
        finite_ess = self.effective_samples[np.isfinite(self.effective_samples)]
        return {
            "method": self.method,
            "wall_time": self.wall_time,
            "components": self.components,
            "largest_component": self.largest_component,
            "exact_components": self.exact_components,
            "enumerated_components": self.enumerated_components,
            "eliminated_components": self.eliminated_components,
            "largest_table": self.largest_table,
            "treewidth": self.treewidth,
            "needed_table": self.needed_table,
            "solvers": list(self.solvers),
            "sampled_components": self.sampled_components,
            "tempered_components": self.tempered_components,
            "retempered_components": self.retempered_components,
            "whole_ladder_components": self.whole_ladder_components,
            "lengthened_components": self.lengthened_components,
            "temperatures": self.temperatures,
            "swap_acceptance": self.swap_acceptance,
            "factors": self.factors,
            "clauses": self.clauses,
            "literals": self.literals,
            "samples": self.samples,
            "burn_in": self.burn_in,
            "chains": self.chains,
            "samplers": dict(self.samplers),
            "unsatisfied_hard": self.unsatisfied_hard,
            "unmet_requirements": self.unmet_requirements,
            "samplesat_acceptance": self.acceptance,
            "max_rhat": float(finite_rhat.max()) if len(finite_rhat) else None,
            "min_effective_samples": float(finite_ess.min()) if len(finite_ess) else None,
            "warnings": list(self.warnings),
        }


@dataclass(frozen=True, eq=False)
class InferenceResult:
    """Marginals (or a MAP state) of the unknown ground atoms of the query predicates.

    ``log_odds`` holds log P / (1 - P) of each marginal, computed without rounding: a
    marginal of 1 - 1e-20 is stored as 1.0 in ``probabilities`` but as 46.05 here.
    ``variable_probabilities`` holds the marginals of the other unknown atoms too.
    """

    index: AtomIndex
    atoms: NDArray[np.int64]
    probabilities: NDArray[np.float64]
    state: NDArray[np.int8] | None
    exact: NDArray[np.bool_]
    diagnostics: Diagnostics
    network: GroundNetwork
    components: Components
    weights: NDArray[np.float64]
    log_odds: NDArray[np.float64] | None = None
    # Marginal of every unknown atom of the solved components (``components.variables``
    # order; NaN where not solved): what an answer averaged over besides the query.
    variable_probabilities: NDArray[np.float64] | None = None

    def __repr__(self) -> str:
        d = self.diagnostics
        kind = "MAP state" if self.state is not None else "marginals"
        return (
            f"InferenceResult({kind} of {len(self.atoms):,} atoms, method {d.method}, "
            f"{int(self.exact.sum()):,} exact, {d.components:,} components, "
            f"{d.wall_time * 1000:.1f} ms)"
        )

    def names(self) -> list[str]:
        """The query atoms' names, as ``Smokes(Anna)``, in the order of ``atoms``."""
        return self.index.format_atoms(self.atoms)

    def marginals(self) -> dict[str, float]:
        """``{"Smokes(Bob)": 0.85, ...}`` in atom-id order."""
        return dict(zip(self.names(), (float(p) for p in self.probabilities), strict=True))

    def probability(self, atom: str) -> float:
        """The marginal of one query atom, however spaced (``"Smokes(Anna, Bob)"``).

        Raises
        ------
        NotQueriedError
            ``atom`` is not a query atom of this result (with the closest ones); also a
            ``KeyError``, as a missing key of :meth:`marginals` was.
        """
        wanted = canonical_atom(atom)
        marginals = self.marginals()
        if wanted not in marginals:
            raise not_a_query_atom(wanted, list(marginals))
        return marginals[wanted]

    def displayed_probabilities(self) -> NDArray[np.float64]:
        """Probabilities as printed: a finite log-odds never shows as certainty.

        Six significant digits would print 1 - 1e-9 as ``1``; such values show as
        0.999999 (and values below 1e-300 as 1e-300) so that only atoms whose log-odds are
        really infinite read 0 or 1.
        """
        p = np.array(self.probabilities, dtype=np.float64)
        if self.log_odds is None:
            return p
        finite = np.isfinite(self.log_odds)
        p[finite] = np.clip(p[finite], 1e-300, 0.999999)
        return p

    def format_result(self) -> str:
        """Alchemy's ``.result`` format: ``Atom(A,B) 0.8123`` per line (0/1 for MAP)."""
        if self.state is not None:
            values = [str(int(v)) for v in self.state]
        else:
            values = [f"{p:.6g}" for p in self.displayed_probabilities()]
        return "".join(f"{n} {v}\n" for n, v in zip(self.names(), values, strict=True))
