"""``context.features=standardized``: the CRP detector in per-dimension standardised units
(a label-free extension; ``mean``, the paper's Eq. 6 as SPEC 2.2 pins it, is the default).

The features stay Eq. 6's (the mean augmented observation of a task's exploration), and so do
the centroids (convex combinations of features, in the same units, as logged). What changes is
the detector's distance: ``||(x - mu_k) / s||^2`` instead of ``||x - mu_k||^2``, where ``s`` is
the per-dimension standard deviation of *all exploration observations seen so far* (the
tasks 1..t explored before assigning task t, the current one included; pooled, every
observation of Eq. 6 weighted once). That is SPEC 2.2's steps 1-5 on the features and
centroids expressed in the current standardised coordinates (the centroid update is a convex
combination, so it commutes with the per-dimension rescaling); assignments already made are
never revised, and test-time ``infer`` uses the scale of the training tasks' explorations. A
dimension whose observations are constant so far (up to rounding) keeps the scale 1: its
differences are zero anyway.

Why: on the locomotion envs one dimension (the appended target velocity, constant within a
task) carries the task, and the others carry exploration noise of unequal scales that swamps
it under one shared sigma. Dividing by the observations' spread weights each dimension by how
precisely its mean is known relative to how much it varies: a noise dimension's mean varies
by about std / sqrt(N) from task to task, the target velocity's by its whole spread.
"""

from __future__ import annotations

import numpy as np

from dacorl.context.crp import CRPContextDetector
from dacorl.context.features import Exploration

#: the values of ``context.features`` (the first is the default, the paper's)
FEATURE_OPTIONS = ("mean", "standardized")
#: a dimension with std below this (relative to 1 + |mean|) counts as constant: scale 1
_CONSTANT = 1e-9


def task_moments(expl: Exploration, i: int) -> tuple[float, np.ndarray, np.ndarray]:
    """(n, mean, M2) of the observations task ``i`` of ``expl`` pools into its feature
    (every stepped observation and each episode's last one), M2 the centred sum of squares."""
    r = expl.task_rollout(i)
    obs = np.concatenate([r.obs[r.mask], r.last_obs]).astype(np.float64)
    mean = obs.mean(axis=0)
    return float(len(obs)), mean, ((obs - mean) ** 2).sum(axis=0)


def merge_moments(
    a: tuple[float, np.ndarray, np.ndarray] | None, b: tuple[float, np.ndarray, np.ndarray]
) -> tuple[float, np.ndarray, np.ndarray]:
    """(n, mean, M2) of two pooled sets of observations (Chan et al.'s parallel update)."""
    if a is None:
        return float(b[0]), np.array(b[1], dtype=np.float64), np.array(b[2], dtype=np.float64)
    (na, ma, m2a), (nb, mb, m2b) = a, b
    tot = na + nb
    delta = mb - ma
    return tot, ma + delta * (nb / tot), m2a + m2b + delta**2 * (na * nb / tot)


def moments_scale(n: float, mean: np.ndarray, m2: np.ndarray) -> np.ndarray:
    """Per-dimension std of pooled moments; 1 where the observations are constant."""
    std = np.sqrt(m2 / n)
    return np.where(std > _CONSTANT * (1.0 + np.abs(mean)), std, 1.0)


class StandardizedCRPDetector(CRPContextDetector):
    """:class:`CRPContextDetector` whose distance divides each dimension by the exploration
    observations' std so far; call :meth:`observe` with a task's exploration before
    :meth:`assign` of its feature (``FeatureContexts`` does). State: plain attributes (the
    pooled moments, the scale), so a checkpoint restores it."""

    def __init__(self, alpha: float, sigma: float):
        super().__init__(alpha, sigma)
        self.obs_n = 0.0
        self.obs_mean: np.ndarray | None = None
        self.obs_m2: np.ndarray | None = None
        self.scale: np.ndarray | None = None

    def observe(self, expl: Exploration) -> None:
        """Pool the observations of every task of ``expl`` into the moments; rescale."""
        for i in range(expl.num_tasks):
            self.observe_moments(*task_moments(expl, i))

    def observe_moments(self, n: float, mean: np.ndarray, m2: np.ndarray) -> None:
        """Pool one task's observation moments (:func:`task_moments`); rescale."""
        acc = None if self.obs_mean is None else (self.obs_n, self.obs_mean, self.obs_m2)
        self.obs_n, self.obs_mean, self.obs_m2 = merge_moments(acc, (n, mean, m2))
        self.scale = moments_scale(self.obs_n, self.obs_mean, self.obs_m2)

    def assign(self, x: np.ndarray) -> int:
        if self.scale is None:
            raise RuntimeError(
                "StandardizedCRPDetector: observe() a task's exploration before "
                "assigning its feature"
            )
        return super().assign(x)

    def _sq(self, x: np.ndarray) -> np.ndarray:
        return (((x - self.centroids) / self.scale) ** 2).sum(axis=1)


def make_detector(features: str, alpha: float, sigma: float) -> CRPContextDetector:
    """The CRP detector of ``context.features``."""
    if features == "mean":
        return CRPContextDetector(alpha=alpha, sigma=sigma)
    if features == "standardized":
        return StandardizedCRPDetector(alpha=alpha, sigma=sigma)
    raise ValueError(
        f"context.features must be one of {', '.join(FEATURE_OPTIONS)} (got {features!r})"
    )
