"""Inference layer: exact enumeration per component, MC-SAT, Gibbs, MaxWalkSAT (MAP)."""

from mlncla.inference._numba_cache import configure_numba_cache

# before any kernel module is imported: their ``@njit(cache=True)`` picks the cache place
configure_numba_cache()

from mlncla.inference.algorithms import ALGORITHMS, LocalSolution, SamplerOptions  # noqa: E402
from mlncla.inference.engine import InferenceOptions, infer  # noqa: E402
from mlncla.inference.explain import Explanation, ExplanationTerm, explain  # noqa: E402
from mlncla.inference.result import Diagnostics, InferenceResult  # noqa: E402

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
