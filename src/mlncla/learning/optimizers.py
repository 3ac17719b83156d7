"""Maximisers for the learning objectives, registered by name.

* ``lbfgs`` -- scipy's L-BFGS-B (generative learning's default);
* ``pscg`` -- preconditioned scaled conjugate gradient (Lowd & Domingos 2007, Alchemy's
  discriminative default): conjugate directions preconditioned by the inverse diagonal
  Hessian; the step along d is (g.d) / (-d.H.d + lambda d.d), with a Levenberg-Marquardt
  lambda adapted to how well the quadratic model predicted the actual gain;
* ``newton`` -- diagonal Newton (the same step rule along the preconditioned gradient);
With a sampled objective (no value, as for components too large to enumerate) the gain of
a step is estimated from the gradients at both ends.

* ``perceptron`` -- voted perceptron (Singla & Domingos 2005): gradient steps of a fixed
  rate, the average of all iterates returned. It does not converge to the optimum; it is
  there for comparison with Alchemy.
* ``adagrad`` -- AdaGrad (Duchi, Hazan & Singer 2011), the weight update of online
  structure learning (OSL, Huynh & Mooney 2011): ``max_iterations`` steps
  x <- x + rate g / (sqrt(sum of g^2 so far) + 1e-8), the last iterate returned. A few
  passes over new data from the current weights, not a run to the optimum. The sum of
  squares may start from a stored one (``OptimizerOptions.accumulator``: a stream's
  earlier steps) and is returned; with ``l1`` > 0 each step is AdaGrad's forward-backward
  (composite mirror descent) update with the L1 penalty l1 |x|: the gradient step above,
  then x_i <- sign(x_i) max(|x_i| - rate l1 / (sqrt(sum of g_i^2) + 1e-8), 0).

Each returns an :class:`OptimizerResult` with the objective after every iteration.

**Stopping rule, relative to the objective's scale.** Weight i has converged when
|g_i| <= tol * max(1, -H_ii): its diagonal-Newton step is below ``tol`` (1e-6) once its
curvature passes 1, an absolute gradient test below that. The curvature grows with the
data, so the rule keeps the same precision *in the weights* from 5 objects to 20,000,
where an absolute gradient test stops being reachable in floating point (the gradient
sums hundreds of thousands of terms); a rare formula, with little curvature, is still
held to a tight gradient. A sampled gradient is only known up to its Monte Carlo error:
there, within three standard errors of zero also counts.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mlncla.learning.objective import Penalized
from mlncla.learning.threads import same_blas_threads
from mlncla.registry import Registry

__all__ = ["OPTIMIZERS", "OptimizerOptions", "OptimizerResult"]


@dataclass(frozen=True, kw_only=True)
class OptimizerOptions:
    """Settings shared by the optimizers.

    Attributes
    ----------
    max_iterations
        The most iterations to run (for ``adagrad``: the number of steps taken).
    gradient_tolerance
        The stopping tolerance per weight, relative to its curvature (see the module).
    learning_rate
        The step size of ``perceptron`` and ``adagrad``.
    accumulator
        ``adagrad`` only: the sums of squared gradients to start from (None: zeros).
    l1
        ``adagrad`` only: the L1 penalty of its forward-backward steps.
    """

    max_iterations: int = 1000
    gradient_tolerance: float = 1e-6  # per weight, relative to its curvature (see above)
    learning_rate: float = 0.01  # perceptron and adagrad only
    # adagrad only: the sums of squared gradients to start from (None: zeros), and the
    # L1 penalty of its forward-backward steps
    accumulator: NDArray[np.float64] | None = None
    l1: float = 0.0


@dataclass(frozen=True, eq=False)
class OptimizerResult:
    """What an optimizer returns.

    Attributes
    ----------
    x
        The free weights found.
    trace
        The objective after every iteration.
    converged, iterations
        Whether the stopping rule was met, and after how many iterations.
    gradient_norm
        The largest absolute gradient at ``x``.
    accumulator
        ``adagrad`` only: the sums of squared gradients at the end.
    """

    x: NDArray[np.float64]
    trace: list[float] = field(default_factory=list)
    converged: bool = False
    iterations: int = 0
    gradient_norm: float = float("inf")
    accumulator: NDArray[np.float64] | None = None  # adagrad: the sums of squares at the end


Progress = Callable[[int, float], None] | None
Optimizer = Callable[[Penalized, NDArray[np.float64], OptimizerOptions, Progress], OptimizerResult]


def lbfgs(
    problem: Penalized,
    x0: NDArray[np.float64],
    options: OptimizerOptions,
    progress: Progress = None,
) -> OptimizerResult:
    trace: list[float] = []

    def negative(x: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        value, gradient = problem.value_and_gradient(x)
        return -value, -gradient

    def callback(intermediate_result: Any) -> None:
        trace.append(-float(intermediate_result.fun))
        if progress is not None:
            progress(len(trace), trace[-1])

    if len(x0) == 0:
        return OptimizerResult(x0, [problem.value_and_gradient(x0)[0]], True, 0, 0.0)
    # Imported here, and without the rest of scipy.optimize: the package costs about
    # 0.3 s of start-up, which the other optimizers (discriminative learning's pscg among
    # them) do without, and minimize alone 0.1 s.
    from mlncla.learning.scipy_minimize import scipy_minimize

    minimize = scipy_minimize()

    with same_blas_threads():  # scipy's own OpenBLAS, loaded just now
        result = minimize(
            negative,
            x0,
            jac=True,
            method="L-BFGS-B",
            callback=callback,
            options={
                "maxiter": options.max_iterations,
                "gtol": options.gradient_tolerance,
                "ftol": 1e-15,
                "maxcor": 20,
            },
        )
    g = problem.value_and_gradient(result.x)[1]
    norm = float(np.max(np.abs(g))) if len(g) else 0.0
    converged = _converged(problem, result.x, g, -problem.hessian_diagonal(result.x), options)
    return OptimizerResult(result.x, trace, converged, int(result.nit), norm)


def _converged(
    problem: Penalized,
    x: NDArray[np.float64],
    g: NDArray[np.float64],
    curvature: NDArray[np.float64],
    options: OptimizerOptions,
) -> bool:
    """The stopping rule of the module docstring."""
    tolerance = options.gradient_tolerance * np.maximum(curvature, 1.0)
    tolerance = np.maximum(tolerance, 3.0 * problem.gradient_error(x))
    return bool(np.all(np.abs(g) <= tolerance))


def _scaled_steps(
    problem: Penalized,
    x0: NDArray[np.float64],
    options: OptimizerOptions,
    progress: Progress,
    conjugate: bool,
) -> OptimizerResult:
    x = np.array(x0, dtype=np.float64)
    value, g = problem.value_and_gradient(x)
    trace = [value]
    lam = 1.0
    direction: NDArray[np.float64] | None = None
    previous_g: NDArray[np.float64] | None = None
    previous_pg: NDArray[np.float64] | None = None
    norm = float(np.max(np.abs(g))) if len(g) else 0.0
    iterations = 0
    converged = False
    for iterations in range(1, options.max_iterations + 1):
        curvature = -problem.hessian_diagonal(x)
        if _converged(problem, x, g, curvature, options):
            converged = True
            iterations -= 1
            break
        precond = 1.0 / np.maximum(curvature, 1e-12)
        pg = precond * g
        if (
            conjugate
            and direction is not None
            and previous_g is not None
            and previous_pg is not None
        ):
            beta = max(
                0.0,
                float(np.dot(g - previous_g, pg))
                / max(float(np.dot(previous_g, previous_pg)), 1e-300),
            )
            direction = pg + beta * direction
            if np.dot(direction, g) <= 0:  # not an ascent direction: restart
                direction = pg
        else:
            direction = pg
        d_h_d = -float(np.dot(direction, problem.hessian_vector(x, direction)))
        d_g = float(np.dot(direction, g))
        accepted = False
        for _ in range(60):
            step = d_g / (d_h_d + lam * float(np.dot(direction, direction)))
            candidate = x + step * direction
            new_value, new_g = problem.value_and_gradient(candidate)
            predicted = step * d_g - 0.5 * step * step * d_h_d
            if np.isnan(new_value) or np.isnan(value):
                # Sampled objectives have no value: estimate the gain from the gradients
                # at both ends of the step (trapezoid rule along the segment).
                actual = 0.5 * step * float(np.dot(direction, g + new_g))
            else:
                actual = new_value - value
            if actual >= 0:
                accepted = True
                break
            lam *= 4.0
        if not accepted:  # no step along d improves: we are at the optimum up to rounding
            converged = _converged(problem, x, g, curvature, options)
            iterations -= 1
            break
        ratio = actual / predicted if predicted > 0 else 1.0
        if ratio > 0.75:
            lam = max(lam / 2.0, 1e-12)
        elif ratio < 0.25:
            lam *= 4.0
        previous_g, previous_pg = g, pg
        x, value, g = candidate, new_value, new_g
        trace.append(value)
        norm = float(np.max(np.abs(g))) if len(g) else 0.0
        if progress is not None:
            progress(iterations, value)
    if not converged:
        converged = _converged(problem, x, g, -problem.hessian_diagonal(x), options)
    return OptimizerResult(x, trace, converged, iterations, norm)


def pscg(
    problem: Penalized,
    x0: NDArray[np.float64],
    options: OptimizerOptions,
    progress: Progress = None,
) -> OptimizerResult:
    return _scaled_steps(problem, x0, options, progress, conjugate=True)


def newton(
    problem: Penalized,
    x0: NDArray[np.float64],
    options: OptimizerOptions,
    progress: Progress = None,
) -> OptimizerResult:
    return _scaled_steps(problem, x0, options, progress, conjugate=False)


def perceptron(
    problem: Penalized,
    x0: NDArray[np.float64],
    options: OptimizerOptions,
    progress: Progress = None,
) -> OptimizerResult:
    x = np.array(x0, dtype=np.float64)
    total = np.zeros_like(x)
    trace = []
    norm = float("inf")
    for iteration in range(1, options.max_iterations + 1):
        value, g = problem.value_and_gradient(x)
        trace.append(value)
        norm = float(np.max(np.abs(g))) if len(g) else 0.0
        x = x + options.learning_rate * g
        total += x
        if progress is not None:
            progress(iteration, value)
    average = total / max(options.max_iterations, 1)
    return OptimizerResult(average, trace, False, options.max_iterations, norm)


def adagrad(
    problem: Penalized,
    x0: NDArray[np.float64],
    options: OptimizerOptions,
    progress: Progress = None,
) -> OptimizerResult:
    x = np.array(x0, dtype=np.float64)
    given = options.accumulator
    squares = np.zeros_like(x) if given is None else np.array(given, dtype=np.float64)
    if squares.shape != x.shape:
        raise ValueError(f"accumulator of shape {squares.shape} for {len(x)} weights")
    trace = []
    g = np.zeros_like(x)
    for iteration in range(1, options.max_iterations + 1):
        value, g = problem.value_and_gradient(x)
        trace.append(value - options.l1 * float(np.abs(x).sum()))
        squares += g * g
        scale = options.learning_rate / (np.sqrt(squares) + 1e-8)
        x = x + scale * g
        if options.l1 > 0:
            x = np.sign(x) * np.maximum(np.abs(x) - scale * options.l1, 0.0)
        if progress is not None:
            progress(iteration, value)
    norm = float(np.max(np.abs(g))) if len(g) else 0.0
    return OptimizerResult(x, trace, False, options.max_iterations, norm, squares)


OPTIMIZERS: Registry[Optimizer] = Registry("optimizer")
OPTIMIZERS.register("lbfgs", lbfgs)
OPTIMIZERS.register("pscg", pscg)
OPTIMIZERS.register("newton", newton)
OPTIMIZERS.register("perceptron", perceptron)
OPTIMIZERS.register("adagrad", adagrad)
