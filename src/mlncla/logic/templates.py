"""``+`` weight templates: one formula per combination of constants of the ``+`` variables.

``IsA(o,+c) => HasAffordance(o,+a)`` over 22 categories and 15 affordances becomes 330
formulas, each with its own weight. Expansion is a pure function of the template and the
current domains, so the template can be kept and re-expanded when domains grow.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from itertools import product

from mlncla.logic.analysis import plus_variables
from mlncla.logic.formula import Constant, Formula
from mlncla.logic.transform import substitute

__all__ = ["expand_template"]


def expand_template(
    formula: Formula, domains: Mapping[str, Sequence[str]]
) -> Iterator[tuple[tuple[tuple[str, str], ...], Formula]]:
    """Yield ``(binding, formula)`` for every combination of the ``+`` variables' constants.

    ``binding`` is ``((variable, constant), ...)`` in the order the ``+`` variables first
    occur; the combinations run in row-major order over the domains as given. A formula
    without ``+`` yields itself once with the empty binding.

    >>> from mlncla.logic.formula import Atom, Variable
    >>> f = Atom("Heads", (Variable("c", plus=True),))
    >>> [b for b, _ in expand_template(f, {"c": ["C1", "C2"]})]
    [(('c', 'C1'),), (('c', 'C2'),)]
    """
    names = plus_variables(formula)
    if not names:
        yield (), formula
        return
    for combo in product(*(domains[name] for name in names)):
        binding = tuple(zip(names, combo, strict=True))
        yield binding, substitute(formula, {n: Constant(c) for n, c in binding})
