"""The sampled part of an answer: which sampler takes which component, and tempering.

``auto`` samples a component by Gibbs when it has no hard factor and no near-deterministic
coupling (|w| >= ``NEAR_DETERMINISTIC_WEIGHT`` on a factor over several atoms), by MC-SAT
when it has hard factors, and by parallel tempering (:mod:`mlncla.inference.tempering`)
when its soft couplings are near-deterministic: there a single-site or slice chain
freezes into the domains its first steps form (friends & smokers with weights 9 / 6.6:
MC-SAT's chains disagree with split-R-hat 46 at 300 people). A Gibbs or MC-SAT component
whose chains disagree all the same (split-R-hat above ``RHAT_LIMIT``) is sampled again by
tempering, and that answer replaces the first; a tempered component whose chains still
disagree on the whole ladder is tempered again, ``LENGTHENING`` times longer, at most
``MAX_LENGTHENINGS`` times. ``method="tempering"`` tempers every
sampled component; ``gibbs`` and ``mcsat`` never temper.

Every sampler is one function of the registry :data:`~mlncla.inference.algorithms.ALGORITHMS`
``(local, SamplerOptions, progress) -> LocalSolution``; this module only chooses.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mlncla.grounding import Components, GroundNetwork
from mlncla.inference.algorithms import ALGORITHMS, LocalSolution, SamplerOptions
from mlncla.inference.chains import per_chain_samples
from mlncla.inference.convergence import RHAT_LIMIT, Unconverged, convergence_warnings
from mlncla.inference.subnetwork import select_components
from mlncla.model.evidence import Evidence

__all__ = [
    "HOTTEST_COUPLING",
    "LENGTHENING",
    "MAX_LENGTHENINGS",
    "NEAR_DETERMINISTIC_WEIGHT",
    "SHORT_LADDER_COUPLING",
    "TEMPERING_CHAINS",
    "TEMPERING_SHARE",
    "SampledPart",
    "near_deterministic",
    "sampler_groups",
    "solve_sampled",
]

# ``auto`` samples a component by Gibbs unless it has a hard factor or one with |w| at
# least this. A single-site Gibbs flip against a factor of weight w is taken with
# probability about e^-w: at |w| = 5 that is 1 in 150 sweeps, so a variable is still
# resampled several times within a default run of 1000 sweeps, and Gibbs (cheaper per
# sweep, and on weakly coupled models mixing better) is accurate; above it the chain
# can freeze, which is what MC-SAT's slice moves and tempering's hot replicas are for.
NEAR_DETERMINISTIC_WEIGHT = 5.0
# ``auto`` tempers with at most this many chains and this share of ``samples``: a round
# costs one sweep per level (12-26 on coupled smokers), and the exchanges decorrelate the
# b = 1 chain within a few rounds, so that 2 chains x 150 kept rounds are about 0.0005
# off a long tempered reference (mean absolute error; split-R-hat 1.03-1.05) at 300 and
# 1000 people, where 1000 MC-SAT steps are 0.04 off (benchmarks/bench_coupled.py).
TEMPERING_CHAINS = 2
TEMPERING_SHARE = 0.3
# Tempering's hottest level puts the heaviest soft coupling at this weight; there a chain
# forgets its start even inside a dense cluster (six atoms tied pairwise by weight 6:
# a flip against five couplings of 0.5 is taken every few sweeps). A component without
# a heavier coupling has nothing to temper and is not sampled again.
HOTTEST_COUPLING = 0.5
# ``auto`` tempers with a shorter ladder first, heaviest coupling at this weight: on a
# sparse network (coupled smokers) chains mix there already, and the levels between it
# and HOTTEST_COUPLING, where the score spreads most, are half the ladder (at 1000 people
# 24 levels instead of 46, and with the same budget split-R-hat 1.05 instead of 1.16-1.23).
# In a dense cluster the chains stay where they start (couplings of 2 five times against
# a flip), their split-R-hat says so, and auto tempers those components again with the
# whole ladder.
SHORT_LADDER_COUPLING = 2.0
# A component whose chains disagree even on the whole ladder has too few round trips
# between the hottest and the coldest level for its budget (friends & smokers, 60 people:
# 15 levels swapping 30 % of the time, 2 x 300 kept rounds; R-hat 2.2 and 4.1 in 2 of 4
# seeds, 0.6 off). ``auto`` tempers it again with LENGTHENING times the rounds and burn-in,
# at most MAX_LENGTHENINGS times (so at most 16 x the rounds of the first tempering).
LENGTHENING = 4
MAX_LENGTHENINGS = 2

Progress = Callable[[int, int], None] | None


@dataclass(eq=False)
class SampledPart:
    """The sampled components' answers, per global variable (``variables``), and what the
    diagnostics report about them."""

    variables: list[NDArray[np.int64]] = field(default_factory=list)
    solutions: list[LocalSolution] = field(default_factory=list)
    samplers: dict[str, int] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    unconverged: list[Unconverged] = field(default_factory=list)
    failures: int = 0
    tempered: int = 0  # components tempered (directly or after their chains disagreed)
    retempered: int = 0  # of which after a plain sampler's chains disagreed
    whole_ladder: int = 0  # of which again with the whole ladder after the short one's
    lengthened: int = 0  # of which again, longer, after the whole ladder's disagreed

    def tempering_diagnostics(self) -> dict[str, Any]:
        """The :class:`~mlncla.inference.result.Diagnostics` fields about tempering."""
        reports = [r.tempering for r in self.solutions if r.tempering is not None]
        rates = [min(r.swap_acceptance, default=1.0) for r in reports]
        return {
            "tempered_components": self.tempered,
            "retempered_components": self.retempered,
            "whole_ladder_components": self.whole_ladder,
            "lengthened_components": self.lengthened,
            "temperatures": max((r.levels for r in reports), default=0),
            "swap_acceptance": min(rates, default=None),
        }


def near_deterministic(
    network: GroundNetwork, components: Components, w: NDArray[np.float64]
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Per component: (has a hard factor, has a soft one over several atoms with |w| >=
    NEAR_DETERMINISTIC_WEIGHT). A heavy factor on one atom (merged unit clauses: a person
    with four smoking friends gets 4 x 2.2 on Smokes) is only a strong field on that
    atom, which a Gibbs update samples exactly; it is couplings that freeze a chain."""
    literals = np.diff(network.clause_literal_ptr[network.factor_clause_ptr])
    heavy = np.abs(network.factor_weights(w)) >= NEAR_DETERMINISTIC_WEIGHT
    owner = components.component_of_factor
    out = []
    for flagged in (network.factor_hard, heavy & (literals > 1) & ~network.factor_hard):
        per_component = np.zeros(components.count, dtype=bool)
        per_component[owner[flagged & (owner >= 0)]] = True
        out.append(per_component)
    return out[0], out[1]


def heaviest_coupling(
    network: GroundNetwork, components: Components, w: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Per component: the largest |w| of a soft factor over several atoms (0 if none)."""
    literals = np.diff(network.clause_literal_ptr[network.factor_clause_ptr])
    coupling = (literals > 1) & ~network.factor_hard & (components.component_of_factor >= 0)
    out = np.zeros(components.count)
    weights = np.abs(network.factor_weights(w))
    np.maximum.at(out, components.component_of_factor[coupling], weights[coupling])
    return out


def sampler_groups(
    method: str,
    network: GroundNetwork,
    components: Components,
    sampled: NDArray[np.int64],
    w: NDArray[np.float64],
) -> list[tuple[str, NDArray[np.int64]]]:
    """Which algorithm solves which of the sampled components (see the module text)."""
    if not len(sampled):
        return []
    if method == "map":
        return [("maxwalksat", sampled)]
    if method in ("gibbs", "mcsat", "tempering"):
        return [(method, sampled)]
    hard, heavy = (flags[sampled] for flags in near_deterministic(network, components, w))
    groups = [
        ("gibbs", sampled[~hard & ~heavy]),
        ("mcsat", sampled[hard]),
        ("tempering", sampled[heavy & ~hard]),
    ]
    return [(name, group) for name, group in groups if len(group)]


def _seed(seed: int | None, k: int) -> int | None:
    if seed is None:
        return None
    return int(np.random.SeedSequence([seed, k]).generate_state(1, dtype=np.uint64)[0] >> 1)


def solve_sampled(
    network: GroundNetwork,
    components: Components,
    evidence: Evidence,
    groups: list[tuple[str, NDArray[np.int64]]],
    w: NDArray[np.float64],
    options: SamplerOptions,
    *,
    auto: bool,
    progress: Progress = None,
) -> SampledPart:
    """Run each group's sampler (``options`` with a seed per group); with ``auto``, temper
    within auto's budget, first with the short ladder, and sample again by tempering (with
    the whole ladder after the short one) the components whose chains disagree."""
    part = SampledPart()
    kept = per_chain_samples(options.samples, options.chains)
    per_group = options.chains * (options.burn_in + kept)
    short = SHORT_LADDER_COUPLING if auto else None
    # (algorithm, components, tempering's hottest coupling: None for its default, how many
    # times lengthened)
    plan = [(name, group, short if name == "tempering" else None, 0) for name, group in groups]
    k = 0
    while k < len(plan):
        name, group, hottest, lengthenings = plan[k]
        local = select_components(network, components, group, w)
        scale = LENGTHENING**lengthenings
        run = _options(
            name, options, _seed(options.seed, k), auto=auto, hottest=hottest, scale=scale
        )
        report = None
        if progress is not None:

            def report(done: int, total: int, offset: int = k * per_group) -> None:
                progress(offset + done * per_group // max(total, 1), len(plan) * per_group)

        result = ALGORITHMS.get(name)(local, run, report)
        if name == "tempering" and hottest != HOTTEST_COUPLING:
            part.tempered += len(group)
        again = np.zeros(local.n_components, dtype=bool)
        # a plain sampler's, the short ladder's or the whole ladder's chains disagree:
        # temper (again: on the whole ladder, then longer)
        may_retry = name in ("gibbs", "mcsat") or (
            name == "tempering" and (hottest == short or lengthenings < MAX_LENGTHENINGS)
        )
        if may_retry and short is not None and result.rhat is not None:  # short: auto
            worst = np.full(local.n_components, 1.0)
            np.maximum.at(worst, local.component, np.nan_to_num(result.rhat, nan=1.0))
            temperable = heaviest_coupling(network, components, w)[group] > HOTTEST_COUPLING
            again = (worst > RHAT_LIMIT) & temperable
        if again.any():
            # keep the rest of this group's answers; the tempered run replaces these
            result = _subset(result, ~np.isin(local.component, np.flatnonzero(again)))
            local = select_components(network, components, group[~again], w)
            if name == "tempering" and hottest == short:
                plan.append(("tempering", group[again], HOTTEST_COUPLING, 0))
                part.whole_ladder += int(again.sum())
            elif name == "tempering":
                plan.append(("tempering", group[again], HOTTEST_COUPLING, lengthenings + 1))
                part.lengthened += int(again.sum()) if lengthenings == 0 else 0
            else:
                plan.append(("tempering", group[again], short, 0))
                part.retempered += int(again.sum())
        if local.n_variables:
            part.variables.append(local.variables)
            part.solutions.append(result)
            part.samplers[name] = part.samplers.get(name, 0) + local.n_components
            if result.rhat is not None:
                found = convergence_warnings(evidence, components, local, result, name)
                part.warnings += found[0]
                part.unconverged += found[1]
                part.failures += result.failures
        k += 1
    return part


def _options(
    name: str,
    options: SamplerOptions,
    seed: int | None,
    *,
    auto: bool,
    hottest: float | None,
    scale: int = 1,
) -> SamplerOptions:
    samples, chains = options.samples, options.chains
    if name == "maxwalksat":
        chains = 1
    elif name == "tempering" and auto:  # auto's budget (TEMPERING_SHARE); "tempering" asks
        samples = max(1, round(samples * TEMPERING_SHARE * scale))
        chains = min(chains, TEMPERING_CHAINS)
    return SamplerOptions(
        samples=samples,
        burn_in=options.burn_in * scale,
        seed=seed,
        chains=chains,
        keep_chain=False,
        hottest_coupling=hottest,
    )


def _subset(result: LocalSolution, keep: NDArray[np.bool_]) -> LocalSolution:
    """The answers of the local variables ``keep`` (the components kept of a group)."""
    return LocalSolution(
        marginals=result.marginals[keep],
        state=result.state[keep],
        effective_samples=result.effective_samples[keep],
        unsatisfied_hard=result.unsatisfied_hard,
        rhat=None if result.rhat is None else result.rhat[keep],
        failures=result.failures,
        moves=result.moves,
        log_odds=None if result.log_odds is None else result.log_odds[keep],
    )
