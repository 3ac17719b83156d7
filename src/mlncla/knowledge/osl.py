"""OSL, online structure learning (Huynh & Mooney 2011), as a training mode of MLN-CLA.

A step of ``training="osl"`` on the step's databases D and the Knowledge List K::

    y*    <- MAP state of the query atoms of D's objects given D's other atoms, under K
    wrong <- the query atoms whose MAP value differs from their value in D
    for q in wrong (in atom order):
        clauses <- relational pathfinding from q over D's true atoms, guided by the modes
                   (structure.pathfinding), shortest first
    K     <- K + the clauses not in K yet (at most max_clauses), each as a template into
             the category its domain set picks (KnowledgeList.with_templates)
    (w, G) <- AdaGrad-FB with L1 on the conditional log-likelihood of D, every category
             with a query predicate trained jointly from its stored weights w and stored
             sums of squares G (learner._train_categories)
    K     <- K with the trained triplets merged in by the strategy (conflicts as ever),
             then the trained clauses with |w| < min_weight retired (OSL's minWeight)

Only counts bound a step (clauses added, paths per atom, AdaGrad passes), never time:
the same Knowledge List and databases give the same result on any machine, under any
load.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from mlncla.errors import MlnclaError
from mlncla.inference import infer
from mlncla.knowledge.elements import working_signature
from mlncla.knowledge.knowledge_list import FormulaKey, KnowledgeList, template_text
from mlncla.logic.formula import Atom, Constant, Variable
from mlncla.model.evidence import Database
from mlncla.model.mln import MLN, FormulaTemplate, MLNFormula
from mlncla.model.signature import Signature
from mlncla.structure.clauses import Clause
from mlncla.structure.modes import parse_modes, resolve_modes
from mlncla.structure.pathfinding import GroundAtom, find_clauses

__all__ = ["mispredicted", "new_clauses", "retire", "step_modes"]


def step_modes(lines: Sequence[str], signature: Signature) -> Mapping[str, tuple[str, ...]]:
    """The configured mode lines, checked against the declarations (defaults for the rest).

    Raises
    ------
    MlnSyntaxError, UndeclaredPredicateError, ArityError
        A bad mode line (see :func:`mlncla.structure.modes.resolve_modes`).
    """
    return resolve_modes(parse_modes("\n".join(lines), "<modes>"), signature)


def mispredicted(
    knowledge: KnowledgeList,
    databases: Sequence[Database],
    query: Sequence[str],
    exact_max_atoms: int,
    margin: float = 1.0,
) -> list[tuple[GroundAtom, bool]]:
    """The query atoms of the step's objects that the loss-augmented MAP state under
    ``knowledge`` gets wrong, with their true values (closed world: a query atom not
    listed is false).

    As OSL's max-margin view: the MAP state of w . n(x, y) + margin * Hamming(y, y_true),
    a ground unit clause of weight -margin (true atoms) or +margin (false ones) per query
    atom, so an atom right by less than ``margin`` in log-odds counts as wrong too
    (``margin=0``: the plain MAP state)."""
    if not query:
        raise MlnclaError(
            "the osl training mode needs query predicates",
            hint="configure them (kb init --query P, LearnerConfig(query=('P',)))",
        )
    wanted = set(query)
    truth = {
        (lit.predicate, lit.args): lit.truth == 1
        for db in databases
        for lit in db.literals
        if lit.predicate in wanted
    }
    evidence = [
        Database(tuple(lit for lit in db.literals if lit.predicate not in wanted), db.source)
        for db in databases
    ]
    full = knowledge.to_mln()[0]
    mln = _loss_augmented(full, truth, query, databases, margin)
    mln = mln.with_signature(working_signature(mln.signature, mln.templates))
    # The query atoms are those of the step's objects: every grounding of a query predicate
    # over the constants its evidence and the formulas bring.
    result = infer(
        mln, evidence, query=list(query), method="map", exact_max_atoms=exact_max_atoms, seed=0
    )
    assert result.state is not None  # method="map"
    wrong = []
    for atom_id, value in zip(result.atoms, result.state, strict=True):
        atom = result.index.atom(int(atom_id))
        actual = truth.get(atom, False)
        if bool(value) != actual:
            wrong.append((atom, actual))
    return wrong


def _loss_augmented(
    mln: MLN,
    truth: Mapping[GroundAtom, bool],
    query: Sequence[str],
    databases: Sequence[Database],
    margin: float,
) -> MLN:
    """``mln`` with a ground unit clause per query atom of the step's objects (every
    grounding over their first-argument constants), of weight -margin if it is true and
    +margin if false: its MAP state is the loss-augmented one."""
    if margin == 0:
        return mln
    signature = mln.signature
    objects = {lit.args[0]: None for db in databases for lit in db.literals if lit.args}
    templates = list(mln.templates)
    formulas = list(mln.formulas)
    weights = list(mln.weights)
    for name in query:
        declaration = signature.predicate(name)
        if not declaration.domains:
            continue
        pools = [list(objects)] + [
            list(signature.domain(d).constants) for d in declaration.domains[1:]
        ]
        for args in itertools.product(*pools):
            if args[0] not in signature.constant_index(declaration.domains[0]):
                continue
            atom = Atom(name, tuple(Constant(a) for a in args))
            formulas.append(MLNFormula(atom, len(templates)))
            templates.append(FormulaTemplate(atom, 0.0, False, ()))
            weights.append(-margin if truth.get((name, tuple(args)), False) else margin)
    hard = np.concatenate((mln.hard, np.zeros(len(formulas) - len(mln.formulas), dtype=bool)))
    return MLN(signature, templates, formulas, np.zeros(len(formulas)), hard).with_weights(
        np.array(weights, dtype=np.float64)
    )


def new_clauses(
    knowledge: KnowledgeList,
    databases: Sequence[Database],
    wrong: Sequence[tuple[GroundAtom, bool]],
    modes: Mapping[str, tuple[str, ...]],
    query: Sequence[str],
    *,
    max_literals: int,
    max_paths: int,
    max_clauses: int,
) -> list[FormulaTemplate]:
    """Templates of the clauses pathfinding finds from the wrong atoms that the Knowledge
    List does not hold yet (up to renaming and literal order), at most ``max_clauses``:
    every one-literal-body clause of every wrong atom before any longer one."""
    wanted = set(query)
    atoms: list[GroundAtom] = list(
        dict.fromkeys(
            (lit.predicate, lit.args)
            for db in databases
            for lit in db.literals
            if lit.truth == 1 and lit.predicate not in wanted
        )
    )
    known: set[Clause] = set()
    for category in knowledge.categories:
        for template in category.templates:
            clause = Clause.from_formula(template.formula)
            if clause is not None:
                known.add(clause.canonical())
    found: dict[Clause, None] = {}
    per_atom = [
        find_clauses(atom, truth, atoms, modes, max_literals=max_literals, max_paths=max_paths)
        for atom, truth in wrong
    ]
    for length in range(1, max_literals + 1):
        for clauses in per_atom:
            for clause in clauses:
                # body => q and body => !q are one clause up to the sign of the weight:
                # keep the first found (two would double every gradient step)
                pair = {clause, _flipped(clause, wanted)}
                if len(clause) == length and not pair & known and not pair & found.keys():
                    found.setdefault(clause)
    signature = knowledge.signature
    templates = []
    for clause in list(found)[:max_clauses]:
        formula, variable_domains = clause.to_formula(signature)
        templates.append(FormulaTemplate(formula, 0.0, False, variable_domains))
    return templates


def _flipped(clause: Clause, query: set[str]) -> Clause:
    """The clause with its query literals negated, canonical."""
    literals = tuple(lit.negated() if lit.predicate in query else lit for lit in clause.literals)
    return Clause(literals).canonical()


def _is_predicate_unit(template: FormulaTemplate) -> bool:
    """``P(x1, ..., xn)``: a predicate's unit clause (its base rate), never retired."""
    formula = template.formula
    return isinstance(formula, Atom) and all(isinstance(a, Variable) for a in formula.args)


def retire(
    knowledge: KnowledgeList,
    trained: Mapping[FormulaKey, object],
    min_weight: float,
) -> tuple[KnowledgeList, tuple[str, ...]]:
    """Remove the clauses the step trained to |w| < ``min_weight``: single-formula soft
    templates (a ``+`` template or a predicate's unit clause ``P(x, y)`` stays), with
    their triplets."""
    retired: list[str] = []
    categories = []
    for category in knowledge.categories:
        keep = []
        for template in category.templates:
            text = template_text(template)
            key: FormulaKey = (text, ())
            triplet = category.triplets.get(key)
            if (
                not template.hard
                and not template.plus_variables
                and not _is_predicate_unit(template)
                and key in trained
                and triplet is not None
                and not abs(triplet.weight) >= min_weight
            ):
                retired.append(text)
                continue
            keep.append(template)
        if len(keep) == len(category.templates):
            categories.append(category)
            continue
        gone = set(retired)
        triplets = {k: t for k, t in category.triplets.items() if k[0] not in gone}
        if keep or triplets:  # a category left with nothing is gone
            categories.append(
                replace(category, templates=tuple(keep), triplets=triplets, precision_matrix=None)
            )
    if not retired:
        return knowledge, ()
    return replace(knowledge, categories=tuple(categories)), tuple(retired)
