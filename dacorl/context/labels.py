"""Context models that are not inferred: the Oracle's true labels and Naive's single context.

They share the detector's interface (``assign``, ``infer``, ``centroids``, ``counts``,
``num_contexts``) so the multi-head method treats every context source alike.
"""

from __future__ import annotations

import numpy as np


class OracleContexts:
    """Contexts from the generating-cluster labels, numbered in order of first appearance.

    Centroids are running means of the features of each label's tasks; they serve the
    nearest-head initialisation and the choice of head for a label not seen yet.
    """

    posterior_has_new = False  # one-hot over the existing contexts

    def __init__(self):
        self._index: dict[int, int] = {}
        self._sum: list[np.ndarray] = []
        self._m: list[float] = []
        self.last_posterior = np.zeros(0)

    @property
    def centroids(self) -> np.ndarray:
        means = [s / m for s, m in zip(self._sum, self._m, strict=True)]
        return np.array(means).reshape(len(self._m), -1)

    @property
    def counts(self) -> np.ndarray:
        return np.array(self._m, dtype=float)

    @property
    def num_contexts(self) -> int:
        return len(self._m)

    def assign(self, x: np.ndarray, label: int) -> int:
        x = np.asarray(x, dtype=np.float64).ravel()
        label = int(label)
        if label not in self._index:
            self._index[label] = len(self._m)
            self._sum.append(np.zeros_like(x))
            self._m.append(0.0)
        z = self._index[label]
        self._sum[z] = self._sum[z] + x
        self._m[z] += 1.0
        self.last_posterior = np.eye(self.num_contexts)[z]
        return z

    def infer(self, x: np.ndarray, label: int) -> int:
        if int(label) in self._index:
            return self._index[int(label)]
        d = ((self.centroids - np.asarray(x, dtype=np.float64).ravel()) ** 2).sum(axis=1)
        return int(np.argmin(d))


class SingleContext:
    """Every task in context 0 (Naive: no context labels at all)."""

    centroids = np.zeros((1, 0))
    last_posterior = np.ones(1)
    posterior_has_new = False

    def __init__(self):
        self._m = 0.0

    @property
    def counts(self) -> np.ndarray:
        return np.array([self._m])

    @property
    def num_contexts(self) -> int:
        return 1

    def assign(self, x=None, label=None) -> int:
        self._m += 1.0
        return 0

    def infer(self, x=None, label=None) -> int:
        return 0
