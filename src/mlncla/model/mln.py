"""The Markov logic network: templates as written, formulas after ``+`` expansion, weights.

P(X = x) = exp(sum_i w_i n_i(x)) / Z, with n_i the number of true groundings of *formula* i
(formulas are indivisible: a weight is never split over CNF clauses). Hard formulas are
constraints and carry no weight.

Templates are kept next to their expansions, so when domains grow (a new affordance, a new
category) :meth:`MLN.with_signature` expands the new combinations and keeps every learned
weight of the old ones.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mlncla.errors import SourceSpan
from mlncla.logic.analysis import plus_variables
from mlncla.logic.formula import Atom, Formula, Variable
from mlncla.logic.templates import expand_template
from mlncla.model.signature import PredicateDecl, Signature
from mlncla.model.skeletons import SkeletonShape, skeleton_shapes

__all__ = ["MLN", "FormulaTemplate", "MLNFormula", "unit_template"]


@dataclass(frozen=True, slots=True)
class FormulaTemplate:
    """A formula as written in the model, before ``+`` expansion.

    ``weight`` is ``None`` when the model gives none (the formula is soft and its weight
    starts at 0, to be learned). For a template with ``+`` variables it is the starting
    weight of every expansion; without them it is the formula's weight.
    ``variable_domains`` maps every variable to its domain (from the declarations).
    """

    formula: Formula
    weight: float | None = None
    hard: bool = False
    variable_domains: tuple[tuple[str, str], ...] = field(default=(), compare=False)
    span: SourceSpan | None = field(default=None, compare=False, repr=False)

    @property
    def plus_variables(self) -> tuple[str, ...]:
        """The ``+`` variables of the formula, in order of first appearance."""
        return _plus_variables(self.formula)

    @property
    def initial_weight(self) -> float:
        """The weight the template's formulas start from: 0 if none is given or it is hard."""
        return 0.0 if self.weight is None or self.hard else float(self.weight)


@lru_cache(maxsize=1 << 16)
def _plus_variables(formula: Formula) -> tuple[str, ...]:
    # Asked for every template at every grounding and expansion: a knowledge base of
    # thousands of learned clauses would walk their formulas tens of thousands of times.
    return plus_variables(formula)


def unit_template(predicate: PredicateDecl, weight: float | None = None) -> FormulaTemplate:
    """The unit clause ``P(a1, ..., an)`` of a predicate (soft; ``weight`` None: to learn).

    >>> unit_template(PredicateDecl("Friends", ("person", "person"))).variable_domains
    (('a1', 'person'), ('a2', 'person'))
    """
    names = [f"a{i + 1}" for i in range(predicate.arity)]
    atom = Atom(predicate.name, tuple(Variable(n) for n in names))
    return FormulaTemplate(atom, weight, False, tuple(zip(names, predicate.domains, strict=True)))


@dataclass(frozen=True, slots=True)
class MLNFormula:
    """One formula of the network: its template's index and the ``+`` constants used."""

    formula: Formula
    template: int
    binding: tuple[tuple[str, str], ...] = ()


_Scalar = TypeVar("_Scalar", bound=np.generic)


def _readonly(array: NDArray[_Scalar]) -> NDArray[_Scalar]:
    array.setflags(write=False)
    return array


class MLN:
    """Formulas with float64 weights and hard flags over a :class:`Signature`.

    Build one with :meth:`from_templates` (or by parsing a ``.mln`` file); change one with
    the ``with_*`` methods, which return a new MLN. The formulas of each template are
    contiguous and in expansion order (row-major over the ``+`` variables' domains); the
    grounder relies on it, so construct MLNs through these methods.

    Examples
    --------
    >>> from mlncla.logic import Atom, Variable
    >>> from mlncla.model.signature import Domain, PredicateDecl
    >>> sig = Signature((Domain("coin", ("C1", "C2"), declared=True),),
    ...                 (PredicateDecl("Heads", ("coin",)),))
    >>> t = FormulaTemplate(Atom("Heads", (Variable("c", plus=True),)), 1.0,
    ...                     variable_domains=(("c", "coin"),))
    >>> mln = MLN.from_templates(sig, [t])
    >>> len(mln), mln.formulas[1].binding, mln.weights.tolist()
    (2, (('c', 'C2'),), [1.0, 1.0])
    """

    __slots__ = (
        "_formulas",
        "_hard",
        "_plus",
        "_shapes",
        "_signature",
        "_templates",
        "_weights",
        "_weights_given",
    )

    def __init__(
        self,
        signature: Signature,
        templates: Sequence[FormulaTemplate],
        formulas: Sequence[MLNFormula],
        weights: ArrayLike,
        hard: ArrayLike,
        *,
        weights_given: bool = False,
    ) -> None:
        w = np.array(weights, dtype=np.float64, copy=True).reshape(-1)
        h = np.array(hard, dtype=bool, copy=True).reshape(-1)
        if not (len(w) == len(h) == len(formulas)):
            raise ValueError(
                f"{len(formulas)} formulas but {len(w)} weights and {len(h)} hard flags"
            )
        for f in formulas:
            if not 0 <= f.template < len(templates):
                raise ValueError(f"formula refers to template {f.template} of {len(templates)}")
        self._signature = signature
        self._templates = tuple(templates)
        self._formulas = tuple(formulas)
        self._weights: NDArray[np.float64] = _readonly(w)
        self._hard: NDArray[np.bool_] = _readonly(h)
        self._weights_given = weights_given
        # Each template's '+' variables, once asked for (see plus_variables); pickled with
        # the model, so that a model from the model cache need not walk its formulas.
        self._plus: tuple[tuple[str, ...], ...] | None = None
        self._shapes: tuple[SkeletonShape, ...] | None = None  # the same, skeleton_shapes

    # -- construction --------------------------------------------------------------------
    @classmethod
    def from_templates(cls, signature: Signature, templates: Sequence[FormulaTemplate]) -> MLN:
        """Expand every template against the signature's current domains."""
        return cls(signature, templates, (), (), ()).with_signature(signature)

    def with_signature(self, signature: Signature) -> MLN:
        """Re-expand the templates against ``signature``; learned weights are kept.

        A formula already present (same template and ``+`` constants) keeps its weight; a
        new combination starts at its template's weight.
        """
        plus = self.plus_variables
        if self._expands_alike(signature, plus):
            # (the usual case: evidence adds objects, not affordances)
            same = MLN(
                signature,
                self._templates,
                self._formulas,
                self._weights,
                self._hard,
                weights_given=self._weights_given,
            )
            same._keep_derived(self)
            return same
        previous: dict[tuple[int, tuple[tuple[str, str], ...]], int] | None = None
        by_template: list[list[int]] = [[] for _ in self._templates]
        for i, f in enumerate(self._formulas):
            by_template[f.template].append(i)
        formulas: list[MLNFormula] = []
        weights: list[float] = []
        hard: list[bool] = []
        for index, template in enumerate(self._templates):
            var_domains = dict(template.variable_domains)
            pools = {name: signature.domain(var_domains[name]).constants for name in plus[index]}
            if by_template[index] and self._same_pools(template, pools):
                # Nothing new to expand (the usual case: evidence adds objects, not
                # affordances): keep the formulas and their weights as they are.
                members = by_template[index]
                formulas.extend(self._formulas[members[0] : members[-1] + 1])
                weights.extend(self._weights[members[0] : members[-1] + 1].tolist())
                hard.extend(self._hard[members[0] : members[-1] + 1].tolist())
                continue
            if previous is None:
                previous = {(f.template, f.binding): i for i, f in enumerate(self._formulas)}
            for binding, formula in expand_template(template.formula, pools):
                old = previous.get((index, binding))
                formulas.append(MLNFormula(formula, index, binding))
                weights.append(template.initial_weight if old is None else self._weights[old])
                hard.append(template.hard)
        expanded = MLN(
            signature, self._templates, formulas, weights, hard, weights_given=self._weights_given
        )
        expanded._keep_derived(self)
        return expanded

    def _keep_derived(self, source: MLN) -> None:
        """Take ``source``'s derived values where they hold for this model too (the same
        templates; the skeletons also need the same predicate declarations)."""
        self._plus = getattr(source, "_plus", None)
        same_predicates = self._signature.predicates is source._signature.predicates
        if same_predicates or self._signature.predicates == source._signature.predicates:
            self._shapes = getattr(source, "_shapes", None)

    def _expands_alike(self, signature: Signature, plus: tuple[tuple[str, ...], ...]) -> bool:
        """Whether every template has its formulas and ``signature`` gives each ``+``
        variable the constants it has now: re-expanding would then change nothing."""
        if any(size == 0 for size in self.template_sizes()):
            return False
        domains = {
            dict(template.variable_domains)[name]
            for template, names in zip(self._templates, plus, strict=True)
            if names
            for name in names
        }
        return all(
            self._signature.has_domain(domain)
            and self._signature.domain(domain).constants == signature.domain(domain).constants
            for domain in domains
        )

    def _same_pools(self, template: FormulaTemplate, pools: dict[str, tuple[str, ...]]) -> bool:
        var_domains = dict(template.variable_domains)
        return all(
            self._signature.has_domain(var_domains[name])
            and self._signature.domain(var_domains[name]).constants == constants
            for name, constants in pools.items()
        )

    def with_weights(self, weights: ArrayLike) -> MLN:
        """Same formulas with new weights (templates without ``+`` take their formula's).

        Hard formulas carry no weight: their entries are set to 0.
        """
        w = np.array(weights, dtype=np.float64).reshape(-1)
        if len(w) != len(self._formulas):
            raise ValueError(f"expected {len(self._formulas)} weights, got {len(w)}")
        if not np.all(np.isfinite(w[~self._hard])):
            raise ValueError("weights of soft formulas must be finite")
        w[self._hard] = 0.0
        templates = list(self._templates)
        plus = self.plus_variables
        for i, f in enumerate(self._formulas):
            template = templates[f.template]
            if not f.binding and not template.hard and not plus[f.template]:
                templates[f.template] = FormulaTemplate(
                    template.formula,
                    float(w[i]),
                    template.hard,
                    template.variable_domains,
                    template.span,
                )
        weighted = MLN(
            self._signature, templates, self._formulas, w, self._hard, weights_given=True
        )
        weighted._keep_derived(self)  # the same formulas
        return weighted

    # -- access --------------------------------------------------------------------------
    @property
    def plus_variables(self) -> tuple[tuple[str, ...], ...]:
        """Each template's ``+`` variables (``templates[i].plus_variables``), found once
        per model and kept by :meth:`with_signature`, :meth:`with_weights` and pickling."""
        # (getattr: a model pickled by a version without these slots has them unset)
        found: tuple[tuple[str, ...], ...] | None = getattr(self, "_plus", None)
        if found is None:
            found = self._plus = tuple(t.plus_variables for t in self._templates)
        return found

    @property
    def skeleton_shapes(self) -> tuple[SkeletonShape, ...]:
        """The templates that differ only in their constants, grouped by skeleton
        (:func:`mlncla.model.skeletons.skeleton_shapes`), found once per model and kept
        as :attr:`plus_variables` is."""
        found: tuple[SkeletonShape, ...] | None = getattr(self, "_shapes", None)
        if found is None:
            found = self._shapes = skeleton_shapes(
                [(t.formula, t.hard, t.variable_domains) for t in self._templates],
                self.plus_variables,
                self._signature,
            )
        return found

    @property
    def signature(self) -> Signature:
        """The domains and predicates the formulas are over."""
        return self._signature

    @property
    def templates(self) -> tuple[FormulaTemplate, ...]:
        """The formulas as written in the model, before ``+`` expansion."""
        return self._templates

    @property
    def formulas(self) -> tuple[MLNFormula, ...]:
        """The formulas after ``+`` expansion, one per weight; each names its template."""
        return self._formulas

    @property
    def weights(self) -> NDArray[np.float64]:
        """Read-only float64 array, one weight per formula (0 for hard formulas)."""
        return self._weights

    @property
    def weights_given(self) -> bool:
        """Whether every formula's weight was set (by :meth:`with_weights` or learning),
        so that a formula written without a weight has one all the same (0 included);
        inference refuses formulas without a weight otherwise."""
        return self._weights_given

    @property
    def hard(self) -> NDArray[np.bool_]:
        """Read-only bool array: whether each formula is hard."""
        return self._hard

    def template_sizes(self) -> tuple[int, ...]:
        """Number of formulas each template expanded to."""
        counts = [0] * len(self._templates)
        for f in self._formulas:
            counts[f.template] += 1
        return tuple(counts)

    def __len__(self) -> int:
        return len(self._formulas)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MLN):
            return NotImplemented
        return (
            self._signature == other._signature
            and self._templates == other._templates
            and self._formulas == other._formulas
            and np.array_equal(self._weights, other._weights)
            and np.array_equal(self._hard, other._hard)
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return (
            f"MLN({len(self._signature.domains)} domains, "
            f"{len(self._signature.predicates)} predicates, "
            f"{len(self._templates)} templates, {len(self._formulas)} formulas)"
        )
