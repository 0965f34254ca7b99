"""CDKD (IQ of Zhang et al. 2022 adapted to policy gradients, SPEC 4).

Context division by sequential k-means with K fixed in advance on the task features of SPEC 2.1,
a multi-head policy with all K heads from the first period, and DaCoRL's distillation over all
heads. The method is the composition kmeans x fixed x [distill] (dacorl.registry): this module
holds its context model.
"""

from __future__ import annotations

import numpy as np

from dacorl.context.replay import detect, run_features


class SequentialKMeans:
    """Online k-means with K centres: the first K points seed them, later points move their
    nearest centre by ``(x - c) / count`` (a running mean of the points it received).

    Shares the detector interface (``assign``, ``infer``, ``centroids``, ``counts``,
    ``num_contexts``, ``last_posterior``) so the multi-head method treats it like any context
    source.
    """

    posterior_has_new = False  # one-hot over the existing contexts

    def __init__(self, k: int):
        if k < 1:
            raise ValueError(f"method.num_contexts must be >= 1 (got {k})")
        self.k = int(k)
        self._c: list[np.ndarray] = []
        self._m: list[float] = []
        self.last_posterior = np.zeros(0)

    @property
    def centroids(self) -> np.ndarray:
        return np.array(self._c).reshape(len(self._c), -1)

    @property
    def counts(self) -> np.ndarray:
        return np.array(self._m, dtype=float)

    @property
    def num_contexts(self) -> int:
        """Centres in use: min(tasks seen, K)."""
        return len(self._c)

    def assign(self, x: np.ndarray) -> int:
        x = np.asarray(x, dtype=np.float64).ravel()
        if len(self._c) < self.k:  # seeding: the i-th of the first K tasks founds centre i
            self._c.append(x.copy())
            self._m.append(1.0)
            z = len(self._c) - 1
        else:
            z = self.infer(x)
            self._m[z] += 1.0
            self._c[z] = self._c[z] + (x - self._c[z]) / self._m[z]
        self.last_posterior = np.eye(self.k)[z]  # hard assignment
        return z

    def infer(self, x: np.ndarray) -> int:
        """Nearest centre (lowest index on a tie), no update."""
        if not self._c:
            raise RuntimeError("infer() before any assign(): no centre exists yet")
        d = ((self.centroids - np.asarray(x, dtype=np.float64).ravel()) ** 2).sum(axis=1)
        return int(np.argmin(d))


def resolve_num_contexts(cfg) -> tuple[int, str]:
    """K and where it came from: ``method.num_contexts`` if an integer (``"fixed"``), else
    (``auto``) the number of contexts DaCoRL's detector forms on this run's sequence with the
    same alpha, sigma and exploration stream (paper l.485: "consistent with that automatically
    detected by DaCoRL"), replayed here without training."""
    k = cfg.method.num_contexts
    if k != "auto":
        return int(k), "fixed"
    from dacorl.build import build_setup

    setup = build_setup(cfg)
    seq = setup.tasks
    feats = run_features(setup.family, seq.params, seq.perm, cfg.context.feature_episodes, cfg.seed)
    return detect(feats, cfg.context.alpha, cfg.context.sigma).num_contexts, "auto"
