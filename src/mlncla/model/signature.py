"""Domains (types with their constants) and predicate declarations.

A domain is *declared* when the model lists its constants (``person = {Anna, Bob}``, or
``n = {1,...,5}``): a constant outside it in a formula is then an error, while evidence
extends it (as in Alchemy, also an empty ``person = {}``). Other domains (named only in
predicate declarations) are open: they collect constants from formulas and evidence, in
order of first appearance.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import cached_property

from mlncla.errors import SourceSpan

__all__ = ["Domain", "PredicateDecl", "Signature", "closest"]


def closest(name: str, candidates: Iterable[str]) -> str | None:
    """The candidate most similar to ``name`` (case-insensitive), if any is close enough."""
    pool = list(candidates)
    lowered = {c.lower(): c for c in pool}
    match = difflib.get_close_matches(name.lower(), list(lowered), n=1, cutoff=0.6)
    return lowered[match[0]] if match else None


@dataclass(frozen=True)
class Domain:
    """A type: its name, its constants in order, and whether the model declared it."""

    name: str
    constants: tuple[str, ...]
    declared: bool = False
    span: SourceSpan | None = field(default=None, compare=False, repr=False)

    def __len__(self) -> int:
        return len(self.constants)

    @cached_property
    def positions(self) -> Mapping[str, int]:
        """Constant name -> position (built once per domain).

        A domain of every object seen can hold tens of thousands of constants, so the
        copies made by :meth:`as_declared` and :meth:`extended` are handed their
        positions (``cached_property`` keeps them in the instance's ``__dict__``).
        """
        return {c: i for i, c in enumerate(self.constants)}

    def as_declared(self, declared: bool) -> Domain:
        """The same domain, declared (closed) or open."""
        if declared == self.declared:
            return self
        copy = Domain(self.name, self.constants, declared, self.span)
        if "positions" in vars(self):
            vars(copy)["positions"] = self.positions
        return copy

    def extended(self, constants: Iterable[str]) -> Domain:
        """This domain with ``constants`` appended (known ones are skipped)."""
        known = self.positions
        new = tuple(dict.fromkeys(c for c in constants if c not in known))
        if not new:
            return self
        grown = Domain(self.name, self.constants + new, self.declared, self.span)
        if len(new) * 4 < len(self.constants):  # copying beats rebuilding
            positions = dict(known)
            for position, constant in enumerate(new, len(self.constants)):
                positions[constant] = position
            vars(grown)["positions"] = positions
        return grown


@dataclass(frozen=True, slots=True)
class PredicateDecl:
    """``Name(domain, ...)``; ``block`` is the index of the argument marked ``!``, if any.

    A ``!`` block means: for every combination of the other arguments, exactly one value of
    the marked argument makes the atom true (``Outcome(throw, face!)``).

    A *function* (``location locOf(robot)``) is the predicate ``locOf(location, robot)``:
    ``function`` is set, the first argument is the result and it is the block.
    """

    name: str
    domains: tuple[str, ...]
    block: int | None = None
    span: SourceSpan | None = field(default=None, compare=False, repr=False)
    function: bool = False

    def __post_init__(self) -> None:
        if self.function and (not self.domains or self.block != 0):
            raise ValueError(
                f"function {self.name}: the result is the first argument and the block"
            )

    @property
    def arity(self) -> int:
        """The number of arguments."""
        return len(self.domains)


@dataclass(frozen=True, eq=False)
class Signature:
    """Domains and predicates, each in declaration order. Immutable: ``with_*`` returns new.

    >>> sig = Signature().with_domain(Domain("person", ("Anna", "Bob"), declared=True))
    >>> sig = sig.with_predicate(PredicateDecl("Smokes", ("person",)))
    >>> sig.constant_index("person")["Bob"]
    1
    """

    domains: tuple[Domain, ...] = ()
    predicates: tuple[PredicateDecl, ...] = ()
    _domain_map: dict[str, Domain] = field(init=False, repr=False, compare=False)
    _predicate_map: dict[str, PredicateDecl] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_domain_map", {d.name: d for d in self.domains})
        object.__setattr__(self, "_predicate_map", {p.name: p for p in self.predicates})
        if len(self._domain_map) != len(self.domains):
            raise ValueError("duplicate domain names in a Signature")
        if len(self._predicate_map) != len(self.predicates):
            raise ValueError("duplicate predicate names in a Signature")

    def __eq__(self, other: object) -> bool:
        # Domain order carries no meaning (text lists declared domains first); predicate
        # order does (it fixes the ground atom ids).
        if not isinstance(other, Signature):
            return NotImplemented
        return self._domain_map == other._domain_map and self.predicates == other.predicates

    def __hash__(self) -> int:
        return hash((frozenset(self._domain_map.items()), self.predicates))

    # -- lookups -------------------------------------------------------------------------
    def has_domain(self, name: str) -> bool:
        """Whether a domain called ``name`` is declared."""
        return name in self._domain_map

    def domain(self, name: str) -> Domain:
        """The domain called ``name``.

        Raises
        ------
        KeyError
            If there is no such domain (check with :meth:`has_domain`).
        """
        return self._domain_map[name]

    def has_predicate(self, name: str) -> bool:
        """Whether a predicate called ``name`` is declared."""
        return name in self._predicate_map

    def predicate(self, name: str) -> PredicateDecl:
        """The declaration of the predicate called ``name``.

        Raises
        ------
        KeyError
            If there is no such predicate (check with :meth:`has_predicate`).
        """
        return self._predicate_map[name]

    def constant_index(self, domain: str) -> Mapping[str, int]:
        """Constant name -> position in its domain (cached on the domain)."""
        return self._domain_map[domain].positions

    def domain_sizes(self, predicate: str) -> tuple[int, ...]:
        """The size of the domain of each argument of ``predicate``."""
        return tuple(len(self._domain_map[d]) for d in self._predicate_map[predicate].domains)

    # -- construction --------------------------------------------------------------------
    def with_domain(self, domain: Domain) -> Signature:
        """Add a domain, or replace the one with the same name."""
        if domain.name in self._domain_map:
            domains = tuple(domain if d.name == domain.name else d for d in self.domains)
        else:
            domains = (*self.domains, domain)
        return Signature(domains, self.predicates)

    def with_predicate(self, predicate: PredicateDecl) -> Signature:
        """Add a predicate (its domains are created, open and empty, if unknown)."""
        sig = self
        for name in predicate.domains:
            if not sig.has_domain(name):
                sig = sig.with_domain(Domain(name, ()))
        if predicate.name in sig._predicate_map:
            preds = tuple(predicate if p.name == predicate.name else p for p in sig.predicates)
        else:
            preds = (*sig.predicates, predicate)
        return Signature(sig.domains, preds)

    def with_constants(self, additions: Mapping[str, Iterable[str]]) -> Signature:
        """Append constants to domains (known constants are skipped; order is kept).

        This is also how a cumulative learner grows *declared* domains on purpose; the
        parsers refuse constants outside a declared domain before they get here.
        """
        if not additions:
            return self
        domains = []
        changed = False
        for d in self.domains:
            extra = additions.get(d.name)
            if extra is None:
                domains.append(d)
                continue
            grown = d.extended(extra)
            changed = changed or grown is not d
            domains.append(grown)
        unknown = set(additions) - set(self._domain_map)
        if unknown:
            raise KeyError(f"unknown domain(s): {sorted(unknown)}")
        return Signature(tuple(domains), self.predicates) if changed else self
