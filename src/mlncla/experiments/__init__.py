"""Experiments layer: datasets, the paper's experiments, metrics (AUC), plots, sweeps."""

from mlncla.experiments.metrics import roc_auc

__all__ = ["roc_auc"]
