"""A formula compiled for vectorized grounding: CNF literals as index arithmetic.

For a formula with free variables v_1..v_n (domains D_1..D_n), a *binding* is one index
tuple into D_1 x ... x D_n. Each atom literal's ground atom id is

    offset(P) + sum_k stride_k * position_k

where ``position_k`` is either a bound variable's index (``var``) or a fixed constant index,
so one numpy expression grounds a literal for millions of bindings at once. Quantifiers are
expanded over their domains before CNF conversion (Alchemy does the same).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mlncla.logic.analysis import free_variables
from mlncla.logic.formula import Atom, Constant, Equals, Formula, Term, Variable
from mlncla.logic.transform import expand_quantifiers, to_cnf
from mlncla.model.atom_index import AtomIndex
from mlncla.model.signature import Signature

__all__ = ["AtomLiteral", "EqualityLiteral", "FormulaProgram", "compile_formula"]


@dataclass(frozen=True, slots=True)
class AtomLiteral:
    """``offset + sum(strides[k] * (binding[variables[k]] if variables[k] >= 0 else
    constants[k]))``; ``positive`` is the literal's sign."""

    predicate: str
    offset: int
    strides: tuple[int, ...]
    variables: tuple[int, ...]  # -1 where the argument is a constant
    constants: tuple[int, ...]  # constant index where the argument is a constant
    positive: bool


@dataclass(frozen=True, slots=True)
class EqualityLiteral:
    """``left = right`` over binding positions (-1: constant index in ``*_constant``)."""

    left_variable: int
    left_constant: int
    right_variable: int
    right_constant: int
    positive: bool


@dataclass(frozen=True, slots=True)
class FormulaProgram:
    """The CNF of one formula, ready to be grounded over all bindings of its variables."""

    variables: tuple[str, ...]
    variable_sizes: tuple[int, ...]
    clauses: tuple[tuple[AtomLiteral | EqualityLiteral, ...], ...]
    always_true: bool  # the CNF is empty: every grounding is true

    @property
    def bindings(self) -> int:
        """The number of bindings: the product of the variables' domain sizes (1 if none)."""
        return int(np.prod(self.variable_sizes, dtype=np.int64))

    @property
    def literal_count(self) -> int:
        """The number of literals over all clauses."""
        return sum(len(c) for c in self.clauses)

    def literal_atoms(self, binding: tuple[NDArray[np.int64], ...]) -> NDArray[np.int64]:
        """Ground atom ids, shape (bindings, literals); -1 in columns of equalities."""
        n = len(binding[0]) if binding else 1
        literals = [lit for clause in self.clauses for lit in clause]
        out = np.full((n, len(literals)), -1, dtype=np.int64)
        for column, lit in enumerate(literals):
            if isinstance(lit, AtomLiteral):
                ids = np.full(n, lit.offset, dtype=np.int64)
                for stride, var, const in zip(
                    lit.strides, lit.variables, lit.constants, strict=True
                ):
                    ids += stride * (binding[var] if var >= 0 else const)
                out[:, column] = ids
        return out

    def equality_values(self, binding: tuple[NDArray[np.int64], ...]) -> NDArray[np.bool_]:
        """Truth of each equality literal (with its sign), shape (bindings, literals)."""
        n = len(binding[0]) if binding else 1
        literals = [lit for clause in self.clauses for lit in clause]
        out = np.zeros((n, len(literals)), dtype=bool)
        for column, lit in enumerate(literals):
            if isinstance(lit, EqualityLiteral):
                left = binding[lit.left_variable] if lit.left_variable >= 0 else lit.left_constant
                right = (
                    binding[lit.right_variable] if lit.right_variable >= 0 else lit.right_constant
                )
                out[:, column] = (np.asarray(left) == np.asarray(right)) == lit.positive
        return out


def _strides(shape: tuple[int, ...]) -> tuple[int, ...]:
    strides = [1] * len(shape)
    for k in range(len(shape) - 2, -1, -1):
        strides[k] = strides[k + 1] * shape[k + 1]
    return tuple(strides)


def compile_formula(
    formula: Formula,
    variable_domains: dict[str, str],
    index: AtomIndex,
) -> FormulaProgram:
    """Compile ``formula`` (``+`` variables already replaced by constants).

    ``variable_domains`` gives the domain of every variable, free or quantified.
    """
    signature: Signature = index.signature

    def constants_of(variable: str) -> tuple[str, ...]:
        return signature.domain(variable_domains[variable]).constants

    ground = expand_quantifiers(formula, constants_of)
    variables = free_variables(ground)
    position = {name: k for k, name in enumerate(variables)}
    sizes = tuple(len(constants_of(v)) for v in variables)

    def term_index(term: Term, domain: str) -> tuple[int, int]:
        if isinstance(term, Variable):
            return position[term.name], -1
        return -1, signature.constant_index(domain)[term.name]

    clauses = []
    for clause in to_cnf(ground):
        compiled: list[AtomLiteral | EqualityLiteral] = []
        for literal in clause:
            atom = literal.atom
            if isinstance(atom, Atom):
                decl = signature.predicate(atom.predicate)
                shape = index.shapes[atom.predicate]
                pairs = [term_index(t, d) for t, d in zip(atom.args, decl.domains, strict=True)]
                compiled.append(
                    AtomLiteral(
                        atom.predicate,
                        index.offsets[atom.predicate],
                        _strides(shape),
                        tuple(p[0] for p in pairs),
                        tuple(max(p[1], 0) for p in pairs),
                        literal.positive,
                    )
                )
            else:
                compiled.append(
                    _equality(atom, literal.positive, position, variable_domains, signature)
                )
        clauses.append(tuple(compiled))
    return FormulaProgram(variables, sizes, tuple(clauses), always_true=not clauses)


def _equality(
    eq: Equals,
    positive: bool,
    position: dict[str, int],
    variable_domains: dict[str, str],
    signature: Signature,
) -> EqualityLiteral:
    # A constant compared with a variable is looked up in the variable's domain; a
    # constant outside that domain can never be equal (index -2 never matches).
    def side(term: Term, other: Term) -> tuple[int, int]:
        if isinstance(term, Variable):
            return position[term.name], -1
        assert isinstance(term, Constant)
        assert isinstance(other, Variable)
        index = signature.constant_index(variable_domains[other.name])
        return -1, index.get(term.name, -2)

    left = side(eq.left, eq.right)
    right = side(eq.right, eq.left)
    return EqualityLiteral(left[0], left[1], right[0], right[1], positive)
