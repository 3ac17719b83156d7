"""Why an atom got its probability: the ground formulas that touch it and their pull.

For a query atom a and a ground formula f touching it, the contribution is

    c_f = w_f * ([f true with a = 1] - [f true with a = 0])

with every other atom of f held fixed. When a is alone in its component (every query atom
of the affordance MLN is), the contributions add up exactly to the log-odds of a:
log P(a) / (1 - P(a)) = sum_f c_f. Otherwise the other atoms are held at the MAP state (or
at their rounded marginals): the terms then add up to the log-odds of a *given* those
values, which the marginal averages over the other atoms' uncertainty, so the two are
reported side by side (``exact`` is False). The component's unknown atoms that are not
queried (an object's unobserved weight) are listed with their marginals: the answer is
averaged over them. The marginal's log-odds come from the result's
``log_odds`` (accurate where the probability rounds to 0 or 1), never from a rounded P.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mlncla.grounding.network import GroundNetwork
from mlncla.inference.result import InferenceResult, not_a_query_atom
from mlncla.model.inputs import canonical_atom
from mlncla.numeric import logistic
from mlncla.syntax.printer import format_formula

__all__ = ["Explanation", "ExplanationTerm", "explain"]


@dataclass(frozen=True, slots=True)
class ExplanationTerm:
    """One ground formula touching the explained atom, and its pull on the atom's log-odds."""

    formula: int  # index into the MLN's formulas
    text: str  # the formula, '+' constants filled in
    weight: float  # weight of this ground formula (formula weight x multiplicity)
    contribution: float  # its pull on the log-odds: > 0 supports, < 0 opposes
    hard: bool

    @property
    def supports(self) -> bool:
        """Whether the term raises the atom's probability (a positive contribution)."""
        return self.contribution > 0


@dataclass(frozen=True, slots=True)
class Explanation:
    """Why one query atom got its probability: the ground formulas that touch it.

    ``exact`` is True when the atom is alone in its component, so the terms sum to
    ``log_odds``; otherwise the other atoms were held at ``held`` and the terms sum to the
    log-odds given those values. ``averaged`` lists the component's unqueried unknown atoms
    with their marginals.
    """

    atom: str
    probability: float
    log_odds: float
    exact: bool
    terms: tuple[ExplanationTerm, ...]
    held: str = "their rounded marginals"  # what the other atoms were held at
    # Unknown atoms of the component that are not queried (unobserved property values)
    # with their marginals: the answer is averaged over them.
    averaged: tuple[tuple[str, float], ...] = ()

    @property
    def terms_log_odds(self) -> float:
        """The sum of the terms: the log-odds given the held values (inf if a hard one)."""
        return float(sum(t.contribution for t in self.terms))

    def format(self) -> str:
        """A plain-text account, strongest pull first."""
        shown_p = f"{self.probability:.4f}"
        if np.isfinite(self.log_odds) and shown_p in ("0.0000", "1.0000"):
            # 4 decimals would read as certainty; show the small side's size instead
            small = float(logistic(-abs(self.log_odds)))
            shown_p = f"{small:.3g}" if self.log_odds < 0 else f"1 - {small:.3g}"
        if self.exact:
            relation = " = sum of the terms below"
        else:
            relation = (
                f"; the terms below sum to {self.terms_log_odds:+.3f} with the other atoms "
                f"held at {self.held}"
            )
        lines = [f"{self.atom}: P = {shown_p} (log-odds {self.log_odds:+.3f}{relation})"]
        if self.averaged:
            values = ", ".join(f"{name} {p:.3g}" for name, p in self.averaged)
            lines.append(
                f"  averaged over {len(self.averaged)} unobserved atom"
                f"{'' if len(self.averaged) == 1 else 's'} (their probabilities): {values}"
            )
        if not self.terms:
            lines.append("  no ground formula touches it given the evidence")
        shown = [t for t in self.terms if t.hard or t.contribution != 0]
        width = max((len(t.text) for t in shown), default=0)
        for t in shown:
            pull = "hard" if t.hard else f"{t.contribution:+.3f}"
            verdict = (
                "supports" if t.supports else "opposes" if t.contribution < 0 else "constrains"
            )
            lines.append(f"  {pull:>8}  {t.text:<{width}}  {verdict}")
        if len(shown) < len(self.terms):
            lines.append(f"  (and {len(self.terms) - len(shown)} ground formulas of weight 0)")
        return "\n".join(lines)


def explain(result: InferenceResult, atom: str) -> Explanation:
    """Explain the probability of ``atom`` (one of ``result``'s query atoms, spaced in
    any way: ``"HasAffordance(Mug, Grasp)"`` is ``"HasAffordance(Mug,Grasp)"``).

    Raises
    ------
    NotQueriedError
        If ``atom`` is not one of the result's atoms (also a ``KeyError``).
    """
    names = result.names()
    atom = canonical_atom(atom)
    if atom not in names:
        raise not_a_query_atom(atom, names)
    position = names.index(atom)
    atom_id = int(result.atoms[position])
    network = result.network
    components = result.components
    variable = int(components.variable_of(np.array([atom_id], dtype=np.int64))[0])
    component = int(components.component_of_variable[variable])
    alone = int(components.sizes[component]) == 1
    # Other atoms are held at the MAP state if known, else at their rounded marginals.
    held = np.array(network.evidence, dtype=np.int8)
    unknown = held == -1
    if result.state is not None:
        held[result.atoms] = result.state
    else:
        held[result.atoms] = (result.probabilities >= 0.5).astype(np.int8)
    others = components.variables[components.variables_of(component)]
    others = others[~np.isin(others, result.atoms)]
    marginals = result.variable_probabilities
    averaged: tuple[tuple[str, float], ...] = ()
    if len(others) and marginals is not None and result.state is None:
        p_others = marginals[components.variable_of(others)]
        held[others] = (p_others >= 0.5).astype(np.int8)
        _hold_blocks(network, held, others, p_others)
        names_others = result.index.format_atoms(others)
        averaged = tuple(zip(names_others, p_others.tolist(), strict=True))
    held[unknown & (held == -1)] = 0
    literal_factor = network.literal_factor()
    factors = np.unique(literal_factor[network.literal_atom == atom_id])
    terms = []
    for f in factors.tolist():
        values = []
        for a_value in (1, 0):
            held[atom_id] = a_value
            values.append(_factor_true(network, f, held))
        # A factor merged from identical groundings of several formulas (inference merges
        # them, as Alchemy) is listed once per formula, with that formula's share.
        for formula_index, multiplicity in network.factor_terms(f):
            hard = bool(network.mln.hard[formula_index])
            weight = float(result.weights[formula_index]) * multiplicity
            contribution = 0.0 if hard else weight * (int(values[0]) - int(values[1]))
            text = format_formula(network.mln.formulas[formula_index].formula)
            if multiplicity != 1:
                text += f"  (x{multiplicity:g})"
            terms.append(ExplanationTerm(formula_index, text, weight, contribution, hard))
    terms.sort(key=lambda t: -abs(t.contribution))
    p = float(result.probabilities[position])
    if result.log_odds is not None:
        log_odds = float(result.log_odds[position])
    else:
        with np.errstate(divide="ignore"):
            log_odds = (
                float(np.log(p) - np.log1p(-p)) if 0 < p < 1 else float(np.sign(p - 0.5) * np.inf)
            )
    held_at = "the MAP state" if result.state is not None else "their rounded marginals"
    if averaged:
        held_at += " (a block at its most probable value)"
    return Explanation(
        atom, p, log_odds, alone and result.state is None, tuple(terms), held_at, averaged
    )


def _hold_blocks(
    network: GroundNetwork,
    held: NDArray[np.int8],
    atoms: NDArray[np.int64],
    probabilities: NDArray[np.float64],
) -> None:
    """Hold each exactly-one block among ``atoms`` at its most probable value (rounded
    marginals could leave it with none true, a world the block rules out)."""
    ptr, members = network.block_ptr, network.block_atoms
    for b in range(len(ptr) - 1):
        block = members[ptr[b] : ptr[b + 1]]
        inside = np.isin(block, atoms)
        if not inside.any():
            continue
        chosen = block[inside]
        p = probabilities[np.searchsorted(atoms, chosen)]
        held[chosen] = 0
        held[chosen[int(np.argmax(p))]] = 1


def _factor_true(network: GroundNetwork, factor: int, values: NDArray[np.int8]) -> bool:
    fcp, clp = network.factor_clause_ptr, network.clause_literal_ptr
    atoms, positive = network.literal_atom, network.literal_positive
    for c in range(fcp[factor], fcp[factor + 1]):
        lits = slice(clp[c], clp[c + 1])
        if not np.any((values[atoms[lits]] == 1) == positive[lits]):
            return False
    return True
