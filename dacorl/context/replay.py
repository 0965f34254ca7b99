"""The context-detection features a run sees, recomputed without training.

The runner explores each period's task, in period order, with the learning stream
``detection`` (:mod:`dacorl.streams`) before training on it (SPEC 2.1). Replaying
exactly those calls gives the very features, and so the very contexts, that a DaCoRL run of
learning seed ``seed`` forms. CDKD's ``num_contexts=auto`` and the analysis use this.
"""

from __future__ import annotations

import numpy as np

from dacorl import streams
from dacorl.context.crp import CRPContextDetector
from dacorl.context.features import explore
from dacorl.envs.base import TaskFamily


def detection_rng(seed: int) -> np.random.Generator:
    return streams.learning(seed, "detection")


def run_features(
    family: TaskFamily, params: np.ndarray, perm: np.ndarray, episodes: int, seed: int
) -> np.ndarray:
    """(T, d) features of the tasks ``params`` as learning seed ``seed``'s run explores them:
    one task at a time, in order, on a fresh detection stream (same draws, same features)."""
    rng = detection_rng(seed)
    return np.array(
        [
            explore(family, params[i : i + 1], perm, episodes, rng).features[0]
            for i in range(len(params))
        ]
    )


def detect(features: np.ndarray, alpha: float, sigma: float) -> CRPContextDetector:
    """The CRP detector after assigning ``features`` in order (SPEC 2.2)."""
    det = CRPContextDetector(alpha=alpha, sigma=sigma)
    for x in features:
        det.assign(x)
    return det
