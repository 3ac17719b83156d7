"""Knowledge Lists and Knowledge Categories (paper, Definitions 1 and 2).

A :class:`KnowledgeList` holds the predicate declarations P, the domain -> constants map
D (both in a :class:`~mlncla.model.Signature`) and the categories C. A
:class:`KnowledgeCategory` has an index, a domain set, the formula templates it owns and
one triplet (w, z) per formula those templates expand to. A formula's domain set is the
set of domains of every argument of every predicate in it; it joins the category with
exactly that domain set, or founds a new one. A category whose domain set is a subset of
another's is merged into it (into the smallest such superset; ties: the lowest index).

A formula is identified by its *key*: the canonical text of its template and the ``+``
constants it was expanded with, so a template re-expanded over grown domains keeps the
triplets of its old formulas and adds ones for the new combinations (weight: the
template's, count 0).

A category may also hold *unit clauses* ``P(a1, ..., an)`` of its query predicates, the
ones Alchemy's ``learnwts`` adds to every MLN it trains: each category trains its own, so
their key names the category (``("P(a1, a2)", (("#category", "3"),))``) and the same unit
clause can have a weight in several categories; the whole Knowledge List's MLN holds each.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from mlncla.knowledge.expansion import FormulaKey, expansion, template_text
from mlncla.knowledge.strategies import Kept, Strategy, Triplet
from mlncla.logic.analysis import atoms
from mlncla.logic.formula import Atom, Variable
from mlncla.model.mln import MLN, FormulaTemplate, unit_template
from mlncla.model.signature import Signature
from mlncla.syntax.printer import format_formula

__all__ = [
    "FormulaKey",
    "KnowledgeCategory",
    "KnowledgeList",
    "PrecisionMatrix",
    "domain_set",
    "template_text",
    "unit_key",
]

UNIT_MARK = "#category"


def unit_key(predicate: str, arity: int, index: int) -> FormulaKey:
    """The key of category ``index``'s unit clause of ``predicate``."""
    atom = Atom(predicate, tuple(Variable(f"a{i + 1}") for i in range(arity)))
    return format_formula(atom), ((UNIT_MARK, str(index)),)


def is_unit_key(key: FormulaKey) -> bool:
    return len(key[1]) == 1 and key[1][0][0] == UNIT_MARK


def _unit_template(key: FormulaKey, signature: Signature) -> FormulaTemplate:
    return unit_template(signature.predicate(key[0].split("(", 1)[0]), 0.0)


def domain_set(template: FormulaTemplate, signature: Signature) -> frozenset[str]:
    """Domains of all arguments of all predicates of the formula."""
    found: set[str] = set()
    for atom in atoms(template.formula):
        found.update(signature.predicate(atom.predicate).domains)
    return frozenset(found)


@dataclass(frozen=True, eq=False)
class PrecisionMatrix:
    """The full-matrix Laplace precision of some of a category's formulas (``laplace-full``):
    ``values[i, j]`` belongs to formulas ``keys[i]`` and ``keys[j]``."""

    keys: tuple[FormulaKey, ...]
    values: NDArray[np.float64]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PrecisionMatrix):
            return NotImplemented
        return self.keys == other.keys and bool(np.array_equal(self.values, other.values))

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"PrecisionMatrix({len(self.keys)} x {len(self.keys)})"


@dataclass(frozen=True, eq=False)
class KnowledgeCategory:
    """One category of the Knowledge List: the formula templates over a set of domains, and the
    stored triplet of each of their formulas (one per binding of the ``+`` variables).

    Attributes
    ----------
    index
        The category's number, unique in its Knowledge List.
    domains
        Names of the domains the category's formulas range over.
    templates
        The category's formula templates.
    triplets
        Weight, evidence count (and precision, accumulator) of each formula, keyed by
        ``(template text, binding)``.
    precision_matrix
        The full precision matrix of the category's weights, kept by the ``laplace-full``
        strategy only.
    """

    index: int
    domains: frozenset[str]
    templates: tuple[FormulaTemplate, ...]
    triplets: Mapping[FormulaKey, Triplet] = field(default_factory=dict)
    # kept by the laplace-full strategy; a merge of categories falls back to the diagonal
    precision_matrix: PrecisionMatrix | None = None

    @property
    def texts(self) -> tuple[str, ...]:
        """The canonical text of each of the category's templates, in order."""
        return tuple(template_text(t) for t in self.templates)

    def predicates(self) -> tuple[str, ...]:
        """Names of the predicates the category's templates use, in order of first use."""
        names: dict[str, None] = {}
        for template in self.templates:
            for atom in atoms(template.formula):
                names.setdefault(atom.predicate)
        return tuple(names)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, KnowledgeCategory):
            return NotImplemented
        return (
            self.index == other.index
            and self.domains == other.domains
            and self.texts == other.texts
            and dict(self.triplets) == dict(other.triplets)
            and self.precision_matrix == other.precision_matrix
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return (
            f"KnowledgeCategory({self.index}, {{{', '.join(sorted(self.domains))}}}, "
            f"{len(self.templates)} templates, {len(self.triplets):,} triplets)"
        )


@dataclass(frozen=True, eq=False)
class KnowledgeList:
    """What the learner knows: the signature (predicates, domains, constants) seen so far and the
    categories of formulas with their triplets.

    Attributes
    ----------
    signature
        All declarations learned so far.
    categories
        The knowledge categories, in order of creation.
    next_index
        The index the next new category gets.
    """

    signature: Signature
    categories: tuple[KnowledgeCategory, ...] = ()
    next_index: int = 1

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, KnowledgeList):
            return NotImplemented
        return (
            self.signature == other.signature
            and self.categories == other.categories
            and self.next_index == other.next_index
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        sig = self.signature
        return (
            f"KnowledgeList({len(self.categories)} categories, {self.triplet_count():,} "
            f"triplets, {len(sig.predicates)} predicates, {len(sig.domains)} domains)"
        )

    # -- access ----------------------------------------------------------------------
    def category(self, index: int) -> KnowledgeCategory:
        """The category numbered ``index``.

        Raises
        ------
        KeyError
            If no category has that index.
        """
        for c in self.categories:
            if c.index == index:
                return c
        raise KeyError(f"no knowledge category {index}")

    def category_of_predicates(self, predicates: Iterable[str]) -> tuple[int, ...]:
        """Indices of the categories with a formula on any of ``predicates``."""
        wanted = set(predicates)
        return tuple(c.index for c in self.categories if wanted & set(c.predicates()))

    def triplet_count(self) -> int:
        """Number of stored triplets (formulas) over all categories."""
        return sum(len(c.triplets) for c in self.categories)

    # -- building --------------------------------------------------------------------
    @classmethod
    def from_mln(cls, mln: MLN, strategy: Strategy) -> KnowledgeList:
        """The Knowledge List of an MLN: its declarations, domains and categorised formulas,
        with the MLN's weights and evidence count 0."""
        weights = {}
        texts = [template_text(t) for t in mln.templates]
        for f, w in zip(mln.formulas, mln.weights, strict=True):
            weights[(texts[f.template], f.binding)] = Triplet(float(w), 0.0)
        knowledge = cls(mln.signature).with_templates(mln.templates, strategy)
        return knowledge.with_triplets(weights)

    def with_signature(self, signature: Signature) -> KnowledgeList:
        """Grown domains or predicates: templates re-expand (new formulas start at their
        template's weight with count 0) when a domain they expand over has grown."""
        grown = replace(self, signature=signature)
        if all(_pools(c, signature) == _pools(c, self.signature) for c in self.categories):
            return grown
        return grown._expanded()

    def with_templates(
        self, templates: Sequence[FormulaTemplate], strategy: Strategy
    ) -> KnowledgeList:
        """Add formula templates, each to the category of its domain set (new if none)."""
        categories = list(self.categories)
        next_index = self.next_index
        known = {text for c in categories for text in c.texts}
        for template in templates:
            text = template_text(template)
            if text in known:
                continue
            known.add(text)
            domains = domain_set(template, self.signature)
            for k, c in enumerate(categories):
                if c.domains == domains:
                    categories[k] = replace(c, templates=(*c.templates, template))
                    break
            else:
                categories.append(KnowledgeCategory(next_index, domains, (template,), {}))
                next_index += 1
        merged = _merge_subsets(categories, strategy)
        return KnowledgeList(self.signature, tuple(merged), next_index)._expanded()

    def with_triplets(self, updates: Mapping[FormulaKey, Triplet]) -> KnowledgeList:
        """Replace the triplets of the given formulas (other formulas are unchanged)."""
        categories = []
        for c in self.categories:
            changed = {k: updates[k] for k in c.triplets if k in updates}
            categories.append(replace(c, triplets={**c.triplets, **changed}) if changed else c)
        return replace(self, categories=tuple(categories))

    def with_precision_matrices(self, updates: Mapping[int, PrecisionMatrix]) -> KnowledgeList:
        """Replace the precision matrices of the given categories (by index)."""
        if not updates:
            return self
        categories = tuple(
            replace(c, precision_matrix=updates[c.index]) if c.index in updates else c
            for c in self.categories
        )
        return replace(self, categories=categories)

    def _expanded(self) -> KnowledgeList:
        categories = []
        for c in self.categories:
            mln, keys = self.to_mln([c.index])
            triplets = dict(c.triplets)
            for key, weight in zip(keys, mln.weights, strict=True):
                triplets.setdefault(key, Triplet(float(weight), 0.0))
            categories.append(replace(c, triplets=triplets))
        return replace(self, categories=tuple(categories))

    # -- conversion --------------------------------------------------------------------
    def to_mln(
        self, indices: Iterable[int] | None = None, signature: Signature | None = None
    ) -> tuple[MLN, list[FormulaKey]]:
        """The categories (all by default) as one MLN with their current weights, and the
        key of each of its formulas."""
        wanted = None if indices is None else set(indices)
        chosen = [c for c in self.categories if wanted is None or c.index in wanted]
        signature = signature or self.signature
        units = [k for c in chosen for k in c.triplets if is_unit_key(k)]
        templates = [t for c in chosen for t in c.templates]
        templates += [_unit_template(k, signature) for k in units]
        mln, keys = expansion(tuple(templates), signature)
        if units:  # a unit clause has one formula: the last ones are the units, in order
            keys = [*keys[: len(keys) - len(units)], *units]
        triplets: dict[FormulaKey, Triplet] = {}
        for c in chosen:
            triplets.update(c.triplets)
        weights = np.array(
            [
                triplets[k].weight if k in triplets else templates[f.template].initial_weight
                for k, f in zip(keys, mln.formulas, strict=True)
            ]
        )
        return mln.with_weights(weights), keys

    def with_units(self, index: int, predicates: Iterable[str]) -> KnowledgeList:
        """Category ``index`` with a unit clause (weight 0, count 0) for each predicate
        it does not have one for yet."""
        c = self.category(index)
        new = {}
        for name in predicates:
            key = unit_key(name, self.signature.predicate(name).arity, index)
            if key not in c.triplets:
                new[key] = Triplet(0.0, 0.0)
        if not new:
            return self
        updated = replace(c, triplets={**c.triplets, **new})
        return replace(
            self, categories=tuple(updated if x.index == index else x for x in self.categories)
        )


def _pools(category: KnowledgeCategory, signature: Signature) -> tuple[tuple[str, ...], ...]:
    """The constants each '+' variable of the category's templates ranges over."""
    pools = []
    for template in category.templates:
        domains = dict(template.variable_domains)
        for variable in template.plus_variables:
            domain = domains[variable]
            pools.append(signature.domain(domain).constants if signature.has_domain(domain) else ())
    return tuple(pools)


def _merge_subsets(
    categories: list[KnowledgeCategory], strategy: Strategy
) -> list[KnowledgeCategory]:
    """Merge every category whose domain set is a subset of another's into the smallest
    superset (ties: lowest index), until none is left."""
    changed = True
    while changed:
        changed = False
        for small in sorted(categories, key=lambda c: (len(c.domains), c.index)):
            supersets = [c for c in categories if c is not small and small.domains <= c.domains]
            if not supersets:
                continue
            target = min(supersets, key=lambda c: (len(c.domains), c.index))
            categories = [
                merge_categories(target, small, strategy) if c is target else c
                for c in categories
                if c is not small
            ]
            changed = True
            break
    return sorted(categories, key=lambda c: c.index)


def merge_categories(
    into: KnowledgeCategory, other: KnowledgeCategory, strategy: Strategy
) -> KnowledgeCategory:
    """Domain union, templates joined, triplets merged (conflicts by ``strategy``)."""
    texts = set(into.texts)
    templates = into.templates + tuple(t for t in other.templates if template_text(t) not in texts)
    # The merged category's unit clauses are one per predicate: the other's join its own.
    theirs = {
        (key[0], ((UNIT_MARK, str(into.index)),)) if is_unit_key(key) else key: t
        for key, t in other.triplets.items()
    }
    triplets, _ = merge_triplets(into.triplets, theirs, strategy)
    return KnowledgeCategory(into.index, into.domains | other.domains, templates, triplets)


def merge_triplets(
    old: Mapping[FormulaKey, Triplet], new: Mapping[FormulaKey, Triplet], strategy: Strategy
) -> tuple[dict[FormulaKey, Triplet], dict[FormulaKey, Kept | str]]:
    """Triplets of ``new`` merged into ``old``; and per new formula, what happened."""
    merged = dict(old)
    decisions: dict[FormulaKey, Kept | str] = {}
    for key, triplet in new.items():
        if key in merged:
            merged[key], decisions[key] = strategy.merge(merged[key], triplet)
        else:
            merged[key] = triplet
            decisions[key] = "added"
    return merged, decisions
