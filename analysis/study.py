"""One env's task sequence explored as a run explores it, and detected at any alpha.

The runner explores each period's task with the ``detection`` stream (dacorl.streams) before
training on it; replaying exactly that here gives the very features (and so the very K_T) a
DaCoRL run of learning seed ``seed`` sees, at any alpha, in well under a second.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from analysis.detector import detector_assignments
from analysis.grids import log_grid


@dataclass
class Detection:
    """Detection over one task sequence at one alpha."""

    alpha: float
    assignments: np.ndarray  # (T,)
    centroids: np.ndarray  # (K, d) in feature space
    params: np.ndarray  # (T, p) task parameters
    labels: np.ndarray  # (T,) generating clusters
    centroid_params: np.ndarray  # (K, p) the parameter coordinates of each centroid

    @property
    def num_contexts(self) -> int:
        return len(self.centroids)


class DetectionStudy:
    """Features of one env's task sequence as the runner of learning seed ``seed`` sees them."""

    def __init__(self, env_defaults: dict, seed: int, num_tasks: int | None = None):
        from dacorl import streams
        from dacorl.build import build_setup
        from dacorl.context import explore

        c = env_defaults["context"]
        self.sigma = float(c["sigma"])
        setup = build_setup(env_defaults)
        fam, seq = setup.family, setup.tasks
        rng = streams.learning(seed, "detection")  # the runner's context-detection stream
        m = int(c["feature_episodes"])
        # one task at a time, in period order, as the runner does: same draws, same features
        # (a shorter run faces the first num_tasks tasks of the same sequence)
        n = seq.num_tasks if num_tasks is None else min(num_tasks, seq.num_tasks)
        self.features = np.array(
            [explore(fam, seq.params[i : i + 1], seq.perm, m, rng).features[0] for i in range(n)]
        )
        self.params, self.labels = seq.params[:n], seq.labels[:n]
        # where the task parameters sit in the (permuted) augmented observation
        self.param_index = np.argsort(seq.perm)[fam.raw_obs_dim :]
        self._k: dict[float, int] = {}  # alpha -> K_T

    def with_sigma(self, sigma: float) -> DetectionStudy:
        """The same features under another CRP sigma (features do not depend on it)."""
        import copy

        st = copy.copy(self)
        st.sigma, st._k = float(sigma), {}
        return st

    def detect(self, alpha: float) -> Detection:
        from dacorl.context import CRPContextDetector

        det = CRPContextDetector(alpha=alpha, sigma=self.sigma)
        z = np.array([det.assign(x) for x in self.features])
        mu = det.centroids
        return Detection(alpha, z, mu, self.params, self.labels, mu[:, self.param_index])

    def k_of(self, alpha: float) -> int:
        """K_T at ``alpha`` (memoised)."""
        alpha = float(alpha)
        if alpha not in self._k:
            self._k[alpha] = self.detect(alpha).num_contexts
        return self._k[alpha]

    def intervals(self, k_max: int = 8, grid: np.ndarray | None = None) -> dict[int, list[float]]:
        """K -> [lowest, highest] alpha of ``grid`` (default :func:`log_grid`) giving K_T = K,
        for K <= k_max.

        Bisection over the grid points, assuming K_T non-decreasing in alpha up to k_max (a
        larger alpha makes a new context likelier at every step): only the transition points
        are evaluated. Checked against every point of the log grid on navigation Types I-III,
        learning seeds 0-4 (equal everywhere; K_T itself dips by one at a few alphas, only
        where it is above 15), and in the tests.
        """
        grid = log_grid() if grid is None else np.asarray(grid, dtype=float)
        out: dict[int, list[int]] = {}

        def add(k: int, i: int, j: int) -> None:
            if k <= k_max:
                lo, hi = out.setdefault(k, [i, j])
                out[k] = [min(lo, i), max(hi, j)]

        def mark(i: int, j: int) -> None:
            # grid points i..j inclusive have K between k(i) and k(j)
            ki, kj = self.k_of(grid[i]), self.k_of(grid[j])
            if ki > k_max:
                return
            if ki == kj:
                add(ki, i, j)
            elif j - i == 1:
                add(ki, i, i)
                add(kj, j, j)
            else:
                mid = (i + j) // 2
                mark(i, mid)
                mark(mid, j)

        mark(0, len(grid) - 1)
        return {k: [float(grid[lo]), float(grid[hi])] for k, (lo, hi) in sorted(out.items())}

    def intervals_full_grid(
        self, k_max: int = 8, grid: np.ndarray | None = None
    ) -> dict[int, list[float]]:
        """What :meth:`intervals` should give, from K_T at every grid point (no monotonicity
        assumed: a K reached again after a larger one would widen its range over the other's).

        The points are detected by the vectorised detector (:mod:`analysis.detector`), a
        second implementation of SPEC 2.2, not by the runner's ``CRPContextDetector`` that
        :meth:`intervals` calls: equality checks the bisection and the two detectors at once,
        and takes seconds where 12,102 scalar detections took minutes."""
        grid = log_grid() if grid is None else np.asarray(grid, dtype=float)
        out: dict[int, list[float]] = {}
        for a, k in zip(grid.tolist(), self.k_on_grid(grid).tolist(), strict=True):
            if k <= k_max:
                lo, hi = out.setdefault(k, [a, a])
                out[k] = [min(lo, a), max(hi, a)]
        return dict(sorted(out.items()))

    def k_on_grid(self, grid: np.ndarray | None = None) -> np.ndarray:
        """K_T at every point of ``grid`` (default :func:`log_grid`), by the vectorised
        detector (see :meth:`intervals_full_grid`)."""
        grid = log_grid() if grid is None else np.asarray(grid, dtype=float)
        return detector_assignments(self.features, self.sigma, grid)[1]
