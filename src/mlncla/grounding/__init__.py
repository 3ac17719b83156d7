"""Grounding layer: MLN x Evidence -> GroundNetwork (CSR arrays), and its components."""

from mlncla.grounding.components import Components, find_components
from mlncla.grounding.ground import GroundingOptions, estimate_groundings, ground
from mlncla.grounding.network import GroundNetwork

__all__ = [
    "Components",
    "GroundNetwork",
    "GroundingOptions",
    "estimate_groundings",
    "find_components",
    "ground",
]
