"""Incremental context detection with a CRP prior (SPEC 2.2, Alg. 2 of the paper).

The semantics are pinned by the specification; every step below is numbered as there.
"""

from __future__ import annotations

import numpy as np


class CRPContextDetector:
    """Online infinite Gaussian mixture with a Chinese-restaurant-process prior.

    Contexts have centroids ``mu_k`` and counts ``m_k``; one shared, fixed ``sigma``.
    """

    #: the posterior's last entry is the option of a new context (the first task's only one)
    posterior_has_new = True

    def __init__(self, alpha: float, sigma: float):
        if alpha < 0:
            raise ValueError(f"context.alpha must be >= 0 (got {alpha})")
        if sigma <= 0:
            raise ValueError(f"context.sigma must be > 0 (got {sigma})")
        self.alpha = float(alpha)
        self.sigma = float(sigma)
        self._mu: list[np.ndarray] = []
        self._m: list[float] = []
        self.last_posterior: np.ndarray = np.zeros(0)  # over K (+1 when a new one was offered)

    @property
    def centroids(self) -> np.ndarray:
        return np.array(self._mu).reshape(len(self._mu), -1)

    @property
    def counts(self) -> np.ndarray:
        return np.array(self._m, dtype=float)

    @property
    def num_contexts(self) -> int:
        return len(self._mu)

    def posterior(self, x: np.ndarray) -> np.ndarray:
        """p over the K existing contexts and the potential new one (last entry), Eqs. 8-9."""
        sq = self._sq(np.asarray(x, dtype=np.float64))
        with np.errstate(divide="ignore"):  # log(0) = -inf: alpha = 0 never opens a context
            log_w = np.append(np.log(self.counts) - sq / (2 * self.sigma**2), np.log(self.alpha))
        log_w -= log_w.max()  # in log space: 112-dim features underflow otherwise
        w = np.exp(log_w)
        return w / w.sum()

    def assign(self, x: np.ndarray) -> int:
        """Assign a task feature to a context, updating the state; returns z (0-based)."""
        x = np.asarray(x, dtype=np.float64).ravel()
        if not self._mu:  # 1. the first task founds context 0
            self._mu.append(x.copy())
            self._m.append(1.0)
            self.last_posterior = np.ones(1)
            return 0
        p = self.posterior(x)  # 2.
        self.last_posterior = p
        p_old, p_new = p[:-1], p[-1]
        if p_new > p_old.max():  # 3. strict: instantiate the new context
            self._mu.append(x.copy())
            self._m.append(0.0)
            keep = p
        else:
            keep = p_old
        for k, pk in enumerate(keep):  # 4. mu_k <- mu_k + p_k / (m_k + p_k) (x - mu_k)
            denom = self._m[k] + pk
            if denom > 0:
                self._mu[k] = self._mu[k] + (pk / denom) * (x - self._mu[k])
        z = self._nearest(x)  # 5. MAP after the update, lowest index on a tie
        self._m[z] += 1.0
        return z

    def infer(self, x: np.ndarray) -> int:
        """MAP context for x over the existing contexts, without any update (test time)."""
        if not self._mu:
            raise RuntimeError("infer() before any assign(): no context exists yet")
        return self._nearest(np.asarray(x, dtype=np.float64).ravel())

    def _sq(self, x: np.ndarray) -> np.ndarray:
        """Squared distances of x to every centroid (K,) (a subclass may rescale them:
        dacorl.context.standardize)."""
        return ((x - self.centroids) ** 2).sum(axis=1)

    def _nearest(self, x: np.ndarray) -> int:
        # argmin returns the lowest index on a tie, as pinned.
        return int(np.argmin(self._sq(x)))

    def state_dict(self) -> dict:
        return {
            "alpha": self.alpha,
            "sigma": self.sigma,
            "mu": self.centroids.tolist(),
            "m": list(self._m),
        }
