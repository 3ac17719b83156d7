"""Experiments layer: the paper's experiments, metrics (AUC), plots, parallel sweeps."""

from mlncla.experiments.api import EXPERIMENTS, PRESETS, run_experiment
from mlncla.experiments.metrics import roc_auc

__all__ = ["EXPERIMENTS", "PRESETS", "roc_auc", "run_experiment"]
