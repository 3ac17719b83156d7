"""The size of the ground atom table, checked before it is allocated.

Every ground atom of every predicate gets one int8 in an evidence array, so a predicate's
share is the product of its domain sizes, whatever the formulas or the evidence: a typo'd
arity or an open domain that collected thousands of constants can ask for terabytes.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mlncla.errors import GroundingLimitError

if TYPE_CHECKING:
    from mlncla.model.atom_index import AtomIndex

__all__ = ["MAX_GROUND_ATOMS", "check_atom_table"]

# The default bound on the ground atom table, one int8 per atom of every predicate (and a
# copy or two in grounding): 200 million atoms are 200 MB, inside a laptop, and above the
# 10^8 Friends atoms of 10,000 people (the scale benchmarks' largest). A typo'd arity or an
# open domain that collected thousands of constants is refused up front instead of dying
# in an allocation (a 4-ary predicate over 1,000 constants: 10^12 atoms, 931 GiB).
MAX_GROUND_ATOMS = 200_000_000


def _bytes(count: int) -> str:
    size = float(count)
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if size < 1024 or unit == "PiB":
            return f"{size:,.0f} {unit}"
        size /= 1024
    raise AssertionError("unreachable")


def check_atom_table(index: AtomIndex, max_atoms: int) -> None:
    """Refuse an atom table of more than ``max_atoms`` ground atoms, before it exists.

    Every ground atom of every predicate gets one int8 in the evidence array (and a few
    more bytes in inference's working arrays), so the table is sized by the product of
    each predicate's domain sizes, whatever the formulas or the evidence.

    Raises
    ------
    GroundingLimitError
        Naming the largest predicate, the counts and the option that raises the limit.

    Examples
    --------
    >>> from mlncla.model.atom_index import AtomIndex
    >>> from mlncla.model.signature import Domain, PredicateDecl, Signature
    >>> sig = Signature((Domain("t", ("A", "B"), True),), (PredicateDecl("R", ("t", "t")),))
    >>> check_atom_table(AtomIndex(sig), 4)
    >>> check_atom_table(AtomIndex(sig), 3)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    mlncla.errors.GroundingLimitError: the ground atom table would hold 4 ground atoms ...
    """
    if index.size <= max_atoms:
        return
    decl = max(index.signature.predicates, key=lambda p: index.count(p.name))
    sizes = index.shapes[decl.name]
    count = f"{index.count(decl.name):,} atoms"
    if len(sizes) > 1:  # show where the count comes from: 1,000^4 = ...
        product = " x ".join(f"{n:,}" for n in sizes)
        if len(set(sizes)) == 1:
            product = f"{sizes[0]:,}^{len(sizes)}"
        count = f"{product} = {count}"
    raise GroundingLimitError(
        f"the ground atom table would hold {index.size:,} ground atoms (about "
        f"{_bytes(index.size)}), above the limit of {max_atoms:,} ground atoms; largest: "
        f"{decl.name}({','.join(decl.domains)}) with {count}",
        hint="raise the limit (mlncla infer/learn/kb query --max-ground-atoms N, "
        "GroundingOptions(max_atoms=...)) if the memory is there, or give the predicate "
        "fewer arguments or its domains fewer constants",
    )
