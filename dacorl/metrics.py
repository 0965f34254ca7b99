"""Continual-learning metrics (SPEC 5), all derived from the test records.

The transfer matrix ``R[i, j]`` is the test return on task i at the end of period j; forgetting
and the per-task views of every table come from it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def r_bar_ave(r_ave: Sequence[float]) -> float:
    """Eq. 16: the mean of all R_ave evaluations of the run."""
    return float(np.mean(r_ave)) if len(r_ave) else float("nan")


def forgetting(transfer: np.ndarray) -> float:
    """F = mean_i (R_i(i) - R_i(T)): how much each task lost between its own period and the end.

    Uses the periods that have run (columns); tasks without their own period are skipped.
    """
    transfer = np.asarray(transfer, dtype=float)
    done = transfer.shape[1]
    if done == 0:
        return float("nan")
    i = np.arange(min(done, transfer.shape[0]))
    return float(np.mean(transfer[i, i] - transfer[i, done - 1]))


def adjusted_rand_index(labels_true: Sequence[int], labels_pred: Sequence[int]) -> float:
    """Adjusted Rand index (Hubert & Arabie 1985) between two clusterings of the same items."""
    a = np.asarray(labels_true)
    b = np.asarray(labels_pred)
    if len(a) != len(b):
        raise ValueError("label sequences differ in length")
    n = len(a)
    if n < 2:
        return 1.0
    _, ai = np.unique(a, return_inverse=True)
    _, bi = np.unique(b, return_inverse=True)
    table = np.zeros((ai.max() + 1, bi.max() + 1))
    np.add.at(table, (ai, bi), 1)

    def comb2(x):
        return x * (x - 1) / 2

    sum_ij = comb2(table).sum()
    sum_a = comb2(table.sum(axis=1)).sum()
    sum_b = comb2(table.sum(axis=0)).sum()
    expected = sum_a * sum_b / comb2(n)
    max_index = (sum_a + sum_b) / 2
    if max_index == expected:  # both clusterings trivial (one cluster, or all singletons)
        return 1.0
    return float((sum_ij - expected) / (max_index - expected))
