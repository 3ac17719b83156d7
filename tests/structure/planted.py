"""Exact samples of a small MLN with one planted rule, for structure-learning tests.

The MLN (unit weights w_A, w_R, w_B, w_C and the planted clause with weight w)::

    A(person)  R(person, item)  B(item)  C(person)
    w  !A(x) v !R(x, y) v B(y)

Its log-density is  w_A |A| + w_R |R| + w_B |B| + w_C |C| - w sum_y (1 - B(y)) k_y
(+ const), with k_y = #{x : A(x), R(x, y)}. So C is independent of the rest; given
A = S (|S| = m) the items y are independent, R(x, y) for x outside S is Bernoulli(s(w_R)),
the number k_y of R-parents in S has P(k) ~ C(m, k) e^{w_R k} (e^{w_B} + e^{-w k})
(a uniform subset of S), and P(B(y) | k_y) = s(w_B + w k_y). Summing everything out,
P(m) ~ C(n, m) e^{w_A m} Z(m)^{n_items} (1 + e^{w_R})^{n_items (n - m)}, with Z(m) the
sum over k above. Every draw is exact: no Markov chain.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.special import expit, gammaln, logsumexp

from mlncla.model import Database, GroundLiteral, Truth

MODEL = """
A(person)
R(person, item)
B(item)
C(person)
"""
PLANTED = "!A(x) v !R(x, y) v B(y)"
PLANTED_WEIGHT = 2.0


def _log_choose(n: int, k: NDArray[np.int64]) -> NDArray[np.float64]:
    return np.asarray(gammaln(n + 1) - gammaln(k + 1) - gammaln(n - k + 1), dtype=np.float64)


def sample_world(
    rng: np.random.Generator,
    people: int = 100,
    items: int = 100,
    *,
    w: float = PLANTED_WEIGHT,
    w_a: float = 1.5,
    w_r: float = -3.3,
    w_b: float = -1.5,
    w_c: float = 0.0,
) -> Database:
    """One world over people P0.. and items I0.., drawn exactly from the planted MLN.

    Every constant appears in the database (C and B are listed true or false), so the
    open domains get all of them.
    """

    def log_k_weights(m: int) -> NDArray[np.float64]:
        k = np.arange(m + 1)
        return _log_choose(m, k) + w_r * k + np.logaddexp(w_b, -w * k)

    sizes = np.arange(people + 1)
    log_p = np.array(
        [
            _log_choose(people, np.array([m]))[0]
            + w_a * m
            + items * float(logsumexp(log_k_weights(m)))
            + items * (people - m) * float(np.logaddexp(0.0, w_r))
            for m in sizes
        ]
    )
    m = int(rng.choice(sizes, p=np.exp(log_p - logsumexp(log_p))))
    in_a = np.zeros(people, dtype=bool)
    in_a[rng.choice(people, size=m, replace=False)] = True
    parents = np.flatnonzero(in_a)
    r = np.zeros((people, items), dtype=bool)
    r[~in_a, :] = rng.random((people - m, items)) < expit(w_r)
    log_k = log_k_weights(m)
    p_k = np.exp(log_k - logsumexp(log_k))
    b = np.zeros(items, dtype=bool)
    for y in range(items):
        k = int(rng.choice(m + 1, p=p_k))
        r[rng.choice(parents, size=k, replace=False), y] = True
        b[y] = rng.random() < expit(w_b + w * k)
    c = rng.random(people) < expit(w_c)
    person = [f"P{i}" for i in range(people)]
    item = [f"I{i}" for i in range(items)]

    def truth(value: bool) -> Truth:
        return Truth.TRUE if value else Truth.FALSE

    literals = [GroundLiteral("A", (person[i],)) for i in np.flatnonzero(in_a)]
    literals += [GroundLiteral("C", (person[i],), truth(bool(c[i]))) for i in range(people)]
    literals += [GroundLiteral("B", (item[i],), truth(bool(b[i]))) for i in range(items)]
    literals += [
        GroundLiteral("R", (person[x], item[y])) for x, y in zip(*np.nonzero(r), strict=True)
    ]
    return Database(tuple(literals))
