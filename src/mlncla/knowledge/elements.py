"""What a learning step brings: its predicates, domains and constants, known or not, and
the signature they grow the Knowledge List to."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from mlncla.errors import DeclarationError
from mlncla.knowledge.knowledge_list import template_text
from mlncla.logic.analysis import atoms
from mlncla.logic.analysis import constants as formula_constants
from mlncla.logic.analysis import predicates as formula_predicates
from mlncla.logic.formula import Constant
from mlncla.model.evidence import Database, extend_signature
from mlncla.model.mln import MLN, FormulaTemplate
from mlncla.model.signature import Domain, Signature
from mlncla.syntax.printer import format_declaration

__all__ = ["StepElements", "step_elements", "working_signature"]


@dataclass(frozen=True)
class StepElements:
    """What a learning step brings, split into what the Knowledge List already knows and what is
    new: predicates, domains, constants (by domain) and formula texts, with the signature the
    Knowledge List grows to when the step is learned."""

    signature: Signature  # the Knowledge List's signature grown by the step
    known_predicates: tuple[str, ...]
    unknown_predicates: tuple[str, ...]
    known_domains: tuple[str, ...]
    unknown_domains: tuple[str, ...]
    known_constants: dict[str, tuple[str, ...]]
    unknown_constants: dict[str, tuple[str, ...]]
    known_formulas: tuple[str, ...] = ()
    unknown_formulas: tuple[str, ...] = ()

    @property
    def known_fraction(self) -> float:
        """Share of the step's predicates, domains, constants and formulas already known (1.0 for a
        step that brings nothing)."""
        known = (
            len(self.known_predicates)
            + len(self.known_domains)
            + sum(len(v) for v in self.known_constants.values())
            + len(self.known_formulas)
        )
        unknown = (
            len(self.unknown_predicates)
            + len(self.unknown_domains)
            + sum(len(v) for v in self.unknown_constants.values())
            + len(self.unknown_formulas)
        )
        return known / (known + unknown) if known + unknown else 1.0


def _merge_signatures(base: Signature, extra: Signature) -> Signature:
    merged = base
    for domain in extra.domains:
        if merged.has_domain(domain.name):
            known = merged.domain(domain.name)
            constants = tuple(dict.fromkeys(known.constants + domain.constants))
            merged = merged.with_domain(
                Domain(domain.name, constants, known.declared or domain.declared, known.span)
            )
        else:
            merged = merged.with_domain(domain)
    for decl in extra.predicates:
        if merged.has_predicate(decl.name):
            previous = merged.predicate(decl.name)
            if previous.domains == decl.domains and previous.function == decl.function:
                # Only the '!' may change (a property found functional, or no longer):
                # the step's report records it.
                if previous.block != decl.block:
                    merged = merged.with_predicate(decl)
            else:
                raise DeclarationError(
                    f"predicate '{decl.name}' is declared as {format_declaration(decl)} here "
                    f"but as {format_declaration(previous)} in the knowledge base",
                    span=decl.span,
                    hint="a predicate keeps its argument types (only its '!' may change); use "
                    "a new name for a new relation",
                )
        else:
            merged = merged.with_predicate(decl)
    return merged


def step_elements(
    knowledge_signature: Signature,
    mln: MLN | None,
    databases: Sequence[Database],
    known_templates: frozenset[str] = frozenset(),
) -> StepElements:
    """Validate the step's input against the Knowledge List and sort its elements.

    Elements are predicates, domains, constants and formulas (a formula is known when the
    Knowledge List already has its template; ``known_templates`` are their texts).

    Every predicate in a database must be declared, in the knowledge base or in the
    step's MLN; constants of any domain are accepted (domains grow from evidence).

    Raises
    ------
    UndeclaredPredicateError, ArityError, DeclarationError
    """
    grown = (
        knowledge_signature
        if mln is None
        else _merge_signatures(knowledge_signature, mln.signature)
    )
    # Domains grow from evidence, declared ones too: validate against open copies.
    opened = Signature(tuple(d.as_declared(False) for d in grown.domains), grown.predicates)
    extended = extend_signature(opened, databases)
    grown = Signature(
        tuple(d.as_declared(grown.domain(d.name).declared) for d in extended.domains),
        extended.predicates,
    )
    predicates: dict[str, None] = {}
    constants: dict[str, dict[str, None]] = {}
    if mln is not None:
        # The MLN's own elements: predicates its formulas use or it newly declares, and
        # constants its formulas use or its declarations add.
        for template in mln.templates:
            for name in formula_predicates(template.formula):
                predicates.setdefault(name)
        for decl in mln.signature.predicates:
            if not knowledge_signature.has_predicate(decl.name):
                predicates.setdefault(decl.name)
        for declared in mln.signature.domains:
            old = (
                knowledge_signature.constant_index(declared.name)
                if knowledge_signature.has_domain(declared.name)
                else {}
            )
            new = [c for c in declared.constants if c not in old]
            constants.setdefault(declared.name, {}).update(dict.fromkeys(new))
        for template in mln.templates:
            for atom in atoms(template.formula):
                decl = grown.predicate(atom.predicate)
                for term, domain in zip(atom.args, decl.domains, strict=True):
                    if isinstance(term, Constant):
                        constants.setdefault(domain, {})[term.name] = None

    for db in databases:
        for lit in db.literals:
            predicates.setdefault(lit.predicate)
            decl = grown.predicate(lit.predicate)
            for constant, domain in zip(lit.args, decl.domains, strict=True):
                constants.setdefault(domain, {})[constant] = None
    domains = dict.fromkeys(d for p in predicates for d in grown.predicate(p).domains)
    known_c: dict[str, tuple[str, ...]] = {}
    unknown_c: dict[str, tuple[str, ...]] = {}
    for domain, names in constants.items():
        index = (
            knowledge_signature.constant_index(domain)
            if knowledge_signature.has_domain(domain)
            else {}
        )
        known_c[domain] = tuple(c for c in names if c in index)
        unknown_c[domain] = tuple(c for c in names if c not in index)
    texts = [] if mln is None else [template_text(t) for t in mln.templates]
    return StepElements(
        known_formulas=tuple(t for t in texts if t in known_templates),
        unknown_formulas=tuple(t for t in texts if t not in known_templates),
        signature=grown,
        known_predicates=tuple(p for p in predicates if knowledge_signature.has_predicate(p)),
        unknown_predicates=tuple(p for p in predicates if not knowledge_signature.has_predicate(p)),
        known_domains=tuple(d for d in domains if knowledge_signature.has_domain(d)),
        unknown_domains=tuple(d for d in domains if not knowledge_signature.has_domain(d)),
        known_constants={k: v for k, v in known_c.items() if v},
        unknown_constants={k: v for k, v in unknown_c.items() if v},
    )


def working_signature(signature: Signature, templates: Sequence[FormulaTemplate]) -> Signature:
    """The signature to train or query with: every domain keeps its constants if it is
    declared or a '+' template ranges over it; other (open) domains keep only constants
    that formulas mention, so each database brings its own objects and nothing else."""
    keep_all = {d.name for d in signature.domains if d.declared}
    for template in templates:
        domains = dict(template.variable_domains)
        keep_all.update(domains[v] for v in template.plus_variables)
    # Only the open domains are cut down; they can be large (every object seen), so their
    # kept constants are looked up, never scanned.
    mentioned: dict[str, set[str]] = {}
    constants = {c for template in templates for c in formula_constants(template.formula)}
    for domain in signature.domains:
        if domain.name not in keep_all and constants:
            index = signature.constant_index(domain.name)
            mentioned[domain.name] = {c for c in constants if c in index}
    return Signature(
        tuple(
            d
            if d.name in keep_all
            else Domain(
                d.name,
                _in_domain_order(signature, d.name, mentioned.get(d.name, set())),
                d.declared,
                d.span,
            )
            for d in signature.domains
        ),
        signature.predicates,
    )


def _in_domain_order(signature: Signature, domain: str, kept: set[str]) -> tuple[str, ...]:
    if not kept:
        return ()
    return tuple(sorted(kept, key=signature.constant_index(domain).__getitem__))
