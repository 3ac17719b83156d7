"""Inference layer: exact enumeration per component, MC-SAT, Gibbs, MaxWalkSAT (MAP).

The numba kernels load with the first sampled component (exact inference needs none).
"""

from mlncla.inference.algorithms import ALGORITHMS, LocalSolution, SamplerOptions
from mlncla.inference.engine import InferenceOptions, infer
from mlncla.inference.explain import Explanation, ExplanationTerm, explain
from mlncla.inference.result import Diagnostics, InferenceResult

__all__ = [
    "ALGORITHMS",
    "Diagnostics",
    "Explanation",
    "ExplanationTerm",
    "InferenceOptions",
    "InferenceResult",
    "LocalSolution",
    "SamplerOptions",
    "explain",
    "infer",
]
