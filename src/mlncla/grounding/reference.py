"""Naive twins used as test oracles: itertools grounding and brute-force enumeration.

Nothing here is vectorized or incremental; it is written to be obviously right, and is
only usable on tiny networks.
"""

from __future__ import annotations

import itertools
import math
from collections import Counter
from collections.abc import Mapping

from mlncla.logic.analysis import free_variables
from mlncla.logic.formula import (
    And,
    Atom,
    Constant,
    Equals,
    Exists,
    Forall,
    Formula,
    Iff,
    Implies,
    Not,
    Or,
    Term,
)
from mlncla.logic.transform import expand_quantifiers, substitute, to_cnf
from mlncla.model.evidence import Evidence
from mlncla.model.mln import MLN

__all__ = ["FactorKey", "enumerate_marginals", "enumerate_worlds", "evaluate", "naive_ground"]

# A ground factor: its clauses, each a frozenset of (atom id, positive).
FactorKey = frozenset[frozenset[tuple[int, bool]]]


def _atom_id(evidence: Evidence, atom: Atom) -> int:
    names = []
    for term in atom.args:
        assert isinstance(term, Constant), "ground atoms only"
        names.append(term.name)
    return evidence.index.atom_id(atom.predicate, names)


def evaluate(
    formula: Formula,
    truth: Mapping[int, bool],
    evidence: Evidence,
    domain_of: Mapping[str, tuple[str, ...]],
    binding: Mapping[str, str],
) -> bool:
    """First-order truth of ``formula`` under ``binding`` in the world ``truth``."""

    def term(t: Term, env: Mapping[str, str]) -> str:
        return t.name if isinstance(t, Constant) else env[t.name]

    def visit(node: Formula, env: Mapping[str, str]) -> bool:
        match node:
            case Atom(predicate, args):
                names = [term(a, env) for a in args]
                return truth[evidence.index.atom_id(predicate, names)]
            case Equals(left, right):
                return term(left, env) == term(right, env)
            case Not(operand):
                return not visit(operand, env)
            case And(operands):
                return all(visit(o, env) for o in operands)
            case Or(operands):
                return any(visit(o, env) for o in operands)
            case Implies(left, right):
                return (not visit(left, env)) or visit(right, env)
            case Iff(left, right):
                return visit(left, env) == visit(right, env)
            case Exists(names, body) | Forall(names, body):
                pools = [domain_of[n] for n in names]
                results = (
                    visit(body, {**env, **dict(zip(names, combo, strict=True))})
                    for combo in itertools.product(*pools)
                )
                return any(results) if isinstance(node, Exists) else all(results)
        raise TypeError(node)

    return visit(formula, binding)


def _bindings(
    mln: MLN, i: int, evidence: Evidence
) -> tuple[tuple[str, ...], list[tuple[str, ...]], dict[str, tuple[str, ...]]]:
    f = mln.formulas[i]
    var_domains = dict(mln.templates[f.template].variable_domains)
    domain_of = {v: evidence.signature.domain(d).constants for v, d in var_domains.items()}
    names = free_variables(f.formula)
    return names, list(itertools.product(*(domain_of[n] for n in names))), domain_of


def naive_ground(
    mln: MLN, evidence: Evidence
) -> tuple[list[Counter[FactorKey]], list[int], list[int]]:
    """Per formula: undecided factors (with multiplicities), true and false groundings.

    Uses the raw evidence (no exactly-one block propagation).
    """
    mln = mln.with_signature(evidence.signature)
    values = evidence.values
    factors: list[Counter[FactorKey]] = []
    true_counts: list[int] = []
    false_counts: list[int] = []
    for i, f in enumerate(mln.formulas):
        names, bindings, domain_of = _bindings(mln, i, evidence)
        found: Counter[FactorKey] = Counter()
        n_true = n_false = 0
        for combo in bindings:
            ground = substitute(
                f.formula, {n: Constant(c) for n, c in zip(names, combo, strict=True)}
            )
            ground = expand_quantifiers(ground, domain_of)
            clauses: set[frozenset[tuple[int, bool]]] = set()
            is_false = False
            for clause in to_cnf(ground):
                literals: set[tuple[int, bool]] = set()
                satisfied = False
                for lit in clause:
                    if isinstance(lit.atom, Equals):
                        left, right = lit.atom.left, lit.atom.right
                        assert isinstance(left, Constant) and isinstance(right, Constant)
                        if (left.name == right.name) == lit.positive:
                            satisfied = True
                        continue
                    atom_id = _atom_id(evidence, lit.atom)
                    value = int(values[atom_id])
                    if value == -1:
                        literals.add((atom_id, lit.positive))
                    elif (value == 1) == lit.positive:
                        satisfied = True
                if satisfied or any((a, not s) in literals for a, s in literals):
                    continue
                if not literals:
                    is_false = True
                    break
                clauses.add(frozenset(literals))
            if is_false:
                n_false += 1
            elif not clauses:
                n_true += 1
            else:
                found[frozenset(clauses)] += 1
        factors.append(found)
        true_counts.append(n_true)
        false_counts.append(n_false)
    return factors, true_counts, false_counts


def enumerate_worlds(
    mln: MLN, evidence: Evidence, *, max_unknown: int = 16
) -> list[tuple[dict[int, bool], float]]:
    """Every possible world (truth of each atom id) with its log-weight sum_i w_i n_i(x).

    Worlds violating a hard formula or an exactly-one block are left out.

    Raises
    ------
    ValueError
        More than ``max_unknown`` unknown atoms.
    """
    mln = mln.with_signature(evidence.signature)
    index = evidence.index
    unknown = [a for a in range(index.size) if evidence.values[a] == -1]
    if len(unknown) > max_unknown:
        raise ValueError(f"{len(unknown)} unknown atoms; enumeration limited to {max_unknown}")
    groundings = [_bindings(mln, i, evidence) for i in range(len(mln))]
    blocks: list[list[int]] = []
    for decl in evidence.signature.predicates:
        if decl.block is None:
            continue
        groups: dict[tuple[str, ...], list[int]] = {}
        for atom_id in index.span_of(decl.name):
            _, args = index.atom(atom_id)
            rest = args[: decl.block] + args[decl.block + 1 :]
            groups.setdefault(rest, []).append(atom_id)
        blocks.extend(groups.values())
    log_weights: list[float] = []
    worlds: list[dict[int, bool]] = []
    for values in itertools.product((False, True), repeat=len(unknown)):
        truth = {a: bool(evidence.values[a] == 1) for a in range(index.size)}
        truth.update(zip(unknown, values, strict=True))
        if any(sum(truth[a] for a in block) != 1 for block in blocks):
            continue
        score = 0.0
        possible = True
        for i, f in enumerate(mln.formulas):
            names, bindings, domain_of = groundings[i]
            n_true = sum(
                evaluate(
                    f.formula, truth, evidence, domain_of, dict(zip(names, combo, strict=True))
                )
                for combo in bindings
            )
            if mln.hard[i]:
                if n_true != len(bindings):
                    possible = False
                    break
            else:
                score += float(mln.weights[i]) * n_true
        if possible:
            log_weights.append(score)
            worlds.append(truth)
    return list(zip(worlds, log_weights, strict=True))


def enumerate_marginals(mln: MLN, evidence: Evidence, *, max_unknown: int = 16) -> dict[str, float]:
    """P(atom) for every unknown atom, by summing over all worlds.

    Raises
    ------
    ValueError
        More than ``max_unknown`` unknown atoms, or no world is possible.
    """
    found = enumerate_worlds(mln, evidence, max_unknown=max_unknown)
    if not found:
        raise ValueError("no possible world")
    worlds = [truth for truth, _ in found]
    log_weights = [score for _, score in found]
    index = evidence.index
    unknown = [a for a in range(index.size) if evidence.values[a] == -1]
    top = max(log_weights)
    probabilities = [math.exp(s - top) for s in log_weights]
    z = sum(probabilities)
    return {
        index.format_atom(a): sum(p for p, w in zip(probabilities, worlds, strict=True) if w[a]) / z
        for a in unknown
    }
