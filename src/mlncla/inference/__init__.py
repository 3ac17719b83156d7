"""Inference layer: exact enumeration per component, MC-SAT, Gibbs, MaxWalkSAT (MAP)."""

from mlncla.inference.algorithms import ALGORITHMS, LocalSolution, SamplerOptions
from mlncla.inference.engine import InferenceOptions, infer
from mlncla.inference.result import Diagnostics, InferenceResult

__all__ = [
    "ALGORITHMS",
    "Diagnostics",
    "InferenceOptions",
    "InferenceResult",
    "LocalSolution",
    "SamplerOptions",
    "infer",
]
