"""Hypothesis strategies for small random MLNs with evidence (shared by several tests)."""

from __future__ import annotations

from hypothesis import strategies as st

from mlncla.errors import SemanticError
from mlncla.syntax import parse_mln

HEADER = """t = {A, B, C}
u = {D, E}
P(t)
Q(t)
R(t, t)
S(t, u)
"""
ATOMS = (
    [f"P({c})" for c in "ABC"]
    + [f"Q({c})" for c in "ABC"]
    + [f"R({a},{b})" for a in "ABC" for b in "ABC"]
    + [f"S({a},{b})" for a in "ABC" for b in "DE"]
)

_LEAVES = [
    "P(x)",
    "Q(x)",
    "P(y)",
    "Q(y)",
    "R(x, y)",
    "R(y, x)",
    "R(x, x)",
    "S(x, z)",
    "S(y, z)",
    "P(A)",
    "R(x, B)",
    "S(C, z)",
    "x = y",
    "x != y",
    "z = D",
]


@st.composite
def formula_text(draw: st.DrawFn, depth: int = 0) -> str:
    if depth >= 2 or draw(st.booleans()):
        leaf = draw(st.sampled_from(_LEAVES))
        return f"!{leaf}" if draw(st.booleans()) and "=" not in leaf else leaf
    kind = draw(st.sampled_from(["^", "v", "=>", "<=>", "!", "EXIST"]))
    if kind == "!":
        return f"!({draw(formula_text(depth + 1))})"
    if kind == "EXIST":
        return f"(EXIST w (R(x, w) ^ {draw(st.sampled_from(['P(w)', 'Q(w)', '!P(w)']))}))"
    left = draw(formula_text(depth + 1))
    right = draw(formula_text(depth + 1))
    return f"({left} {kind} {right})"


def _well_typed(text: str) -> bool:
    """Every variable must occur in some atom, so that its domain is known."""
    try:
        parse_mln(HEADER + "1 " + text + "\n")
    except SemanticError:
        return False
    return True


@st.composite
def model_text(draw: st.DrawFn, allow_hard: bool = False) -> str:
    lines = [HEADER]
    for _ in range(draw(st.integers(1, 4))):
        text = draw(formula_text().filter(_well_typed))
        if allow_hard and draw(st.integers(0, 5)) == 0:
            lines.append(text + ".")
        else:
            weight = draw(st.floats(-2.5, 2.5, allow_nan=False).map(lambda w: round(w, 3)))
            lines.append(f"{weight} {text}")
    return "\n".join(lines) + "\n"


@st.composite
def evidence_text(draw: st.DrawFn, max_unknown: int = 10) -> str:
    """Evidence over all atoms with at most ``max_unknown`` of them left unknown."""
    marks = draw(
        st.lists(st.sampled_from(["", "!", "?"]), min_size=len(ATOMS), max_size=len(ATOMS))
    )
    unknown = [i for i, m in enumerate(marks) if m == "?"]
    for i in unknown[max_unknown:]:
        marks[i] = "!"
    return "".join(f"{m}{a}\n" for m, a in zip(marks, ATOMS, strict=True))
