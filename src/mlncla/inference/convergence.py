"""Did the sampled components converge? Warnings per component, one summary, ``strict``.

A sampled component has not converged when its chains disagree (split-R-hat above
``RHAT_LIMIT`` at one of its atoms, Gelman et al., *Bayesian Data Analysis*, 3rd ed.,
sec. 11.4) or when SampleSAT could not keep every constraint in some steps (MC-SAT's
slices were then not sampled from their uniform distribution). By default each such
component is a warning and one summary line names the worst; with ``strict`` it is a
:class:`~mlncla.errors.ConvergenceError`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mlncla.errors import ConvergenceError
from mlncla.grounding import Components
from mlncla.inference.algorithms import LocalSolution
from mlncla.inference.subnetwork import LocalNetwork
from mlncla.model.evidence import Evidence

__all__ = ["RHAT_LIMIT", "Unconverged", "check_convergence", "convergence_warnings"]

# Split-R-hat above this flags a sampled component as not converged (Gelman et al.).
RHAT_LIMIT = 1.1
# The largest elimination budget worth advising: InferenceOptions' upper bound (32 GiB).
MAX_TABLE = 1 << 32


@dataclass(frozen=True, slots=True)
class Unconverged:
    """A sampled component whose chains disagree: its sampler, size, R-hat and worst atom."""

    sampler: str
    atoms: int
    rhat: float
    atom: str


def convergence_warnings(
    evidence: Evidence,
    components: Components,
    local: LocalNetwork,
    result: LocalSolution,
    name: str,
) -> tuple[list[str], list[Unconverged]]:
    """One warning per component of ``local`` above ``RHAT_LIMIT`` (and one for SampleSAT
    failures), and those components."""
    assert result.rhat is not None
    worst = np.full(local.n_components, 1.0)
    np.maximum.at(worst, local.component, np.nan_to_num(result.rhat, nan=1.0))
    messages, found = [], []
    for c in np.flatnonzero(worst > RHAT_LIMIT):
        members = np.flatnonzero(local.component == c)
        atom = int(components.variables[local.variables[members[np.argmax(result.rhat[members])]]])
        item = Unconverged(name, len(members), float(worst[c]), evidence.index.format_atom(atom))
        found.append(item)
        messages.append(
            f"{name}: a component of {item.atoms} atoms has not converged (split R-hat "
            f"{item.rhat:.2f} > {RHAT_LIMIT} at {item.atom}); its "
            "marginals may be wrong: raise samples and burn_in, or use another method"
        )
    if result.failures:
        messages.append(
            f"{name}: {result.failures} sampling steps could not keep every constraint "
            "(a SampleSAT walk was cut short); the marginals may be biased"
        )
    return messages, found


def check_convergence(
    unconverged: list[Unconverged],
    failures: int,
    *,
    strict: bool,
    exact_max_table: int,
    needed_table: int = 0,
    tempered: bool = False,
) -> list[str]:
    """The summary line (none if every sampled component converged), or, if ``strict``,
    a :class:`ConvergenceError` carrying it.

    ``needed_table`` is the least table elimination would need on the sampled components
    (0 if unknown); the advice names it when it is within ``MAX_TABLE``. Unless some
    component was ``tempered`` already, it advises parallel tempering.

    >>> check_convergence([], 0, strict=True, exact_max_table=16)
    []
    >>> print(check_convergence([Unconverged("gibbs", 30, 4.2, "P(A)")], 0, strict=False,
    ...                         exact_max_table=16, needed_table=64)[0])
    ... # doctest: +NORMALIZE_WHITESPACE
    not converged: 1 sampled component; the worst has 30 atoms, split R-hat 4.20 at P(A);
    use more samples and burn-in (--samples, --burn-in), --method mcsat, --method
    tempering (parallel tempering), or --exact-max-table 64 so that elimination can solve
    it exactly
    """
    if not unconverged and not failures:
        return []
    advice = ["more samples and burn-in (--samples, --burn-in)"]
    if any(u.sampler == "gibbs" for u in unconverged):
        advice.append("--method mcsat")
    if unconverged and not tempered:
        advice.append("--method tempering (parallel tempering)")
    if exact_max_table == 0:
        advice.append("a non-zero --exact-max-table so that elimination can solve it exactly")
    elif exact_max_table < needed_table <= MAX_TABLE:
        advice.append(f"--exact-max-table {needed_table} so that elimination can solve it exactly")
    hint = "use " + (", ".join(advice[:-1]) + ", or " if len(advice) > 1 else "") + advice[-1]
    if unconverged:
        worst = max(unconverged, key=lambda u: u.rhat)
        plural = "s" if len(unconverged) > 1 else ""
        what = (
            f"{len(unconverged)} sampled component{plural}; the worst has {worst.atoms} "
            f"atoms, split R-hat {worst.rhat:.2f} at {worst.atom}"
        )
        if failures:
            what += f", and {failures} SampleSAT steps cut short"
    else:
        what = f"{failures} SampleSAT steps could not keep every constraint"
    if strict:
        raise ConvergenceError(f"inference has not converged: {what}", hint=hint)
    return [f"not converged: {what}; {hint}"]
