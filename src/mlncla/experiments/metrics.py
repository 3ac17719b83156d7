"""Scores for predicted probabilities against ground truth."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.stats import rankdata

__all__ = ["mean_group_auc", "roc_auc"]


def roc_auc(truth: ArrayLike, scores: ArrayLike) -> float:
    """Area under the ROC curve (Mann-Whitney U; ties count one half).

    >>> roc_auc([0, 0, 1, 1], [0.1, 0.4, 0.35, 0.8])
    0.75

    Raises
    ------
    ValueError
        If ``truth`` has no positives or no negatives.
    """
    y = np.asarray(truth, dtype=bool)
    s = np.asarray(scores, dtype=np.float64)
    positives = int(y.sum())
    negatives = len(y) - positives
    if positives == 0 or negatives == 0:
        raise ValueError("ROC AUC needs both positive and negative examples")
    ranks = rankdata(s)
    return float((ranks[y].sum() - positives * (positives + 1) / 2) / (positives * negatives))


def mean_group_auc(truth: ArrayLike, scores: ArrayLike, groups: ArrayLike) -> float:
    """The mean of the per-group ROC AUCs (Zhu et al.'s mAUC: one group per affordance);
    groups whose truth is all positive or all negative have no AUC and are left out.

    >>> mean_group_auc([0, 1, 0, 1], [0.2, 0.9, 0.8, 0.1], ["a", "a", "b", "b"])
    0.5

    Raises
    ------
    ValueError
        If no group has both positive and negative examples.
    """
    y = np.asarray(truth, dtype=bool)
    s = np.asarray(scores, dtype=np.float64)
    g = np.asarray(groups)
    values = []
    for group in dict.fromkeys(g.tolist()):
        mask = g == group
        if 0 < int(y[mask].sum()) < int(mask.sum()):
            values.append(roc_auc(y[mask], s[mask]))
    if not values:
        raise ValueError("no group has both positive and negative examples")
    return float(np.mean(values))
