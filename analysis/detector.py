"""``CRPContextDetector`` (SPEC 2.2) vectorised over many alphas at once: the assignments and
the number of contexts it gives over a feature sequence, for every alpha of a grid (the blind
choice of sigma and alpha, :mod:`analysis.select`, scores every grid point)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def detector_assignments(
    features: np.ndarray,
    sigma: float,
    alphas: Sequence[float],
    chunk: int = 64,
    scales: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(z, K): the assignments (A, T) and the number of contexts (A,) that
    ``CRPContextDetector(alpha, sigma)`` gives over ``features`` (T, d), for every alpha.

    SPEC 2.2, steps 1-5, vectorised over the alphas (``chunk`` at a time); tested to give the
    detector's very assignments. ``scales`` (T, d): the per-dimension divisors of the
    distances at each step, as ``StandardizedCRPDetector`` has them after observing task t
    (``context.features=standardized``); None: the paper's Euclidean distance.
    """
    x_all = np.asarray(features, dtype=np.float64)
    a = np.asarray(alphas, dtype=np.float64)
    if (a < 0).any():
        raise ValueError("alphas must be >= 0")
    sc = None if scales is None else np.asarray(scales, dtype=np.float64)
    parts = [_detect(x_all, sigma, a[i : i + chunk], sc) for i in range(0, len(a), chunk)]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def _detect(
    x_all: np.ndarray, sigma: float, a: np.ndarray, scales: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    t_max, d = x_all.shape
    n_a = len(a)
    with np.errstate(divide="ignore"):  # alpha = 0: log 0 = -inf never opens a context
        log_a = np.log(a)
    mu = np.zeros((n_a, t_max, d))
    m = np.zeros((n_a, t_max))
    k = np.ones(n_a, dtype=int)
    z = np.zeros((n_a, t_max), dtype=int)
    rows = np.arange(n_a)
    mu[:, 0] = x_all[0]  # 1. the first task founds context 0
    m[:, 0] = 1.0
    var = sigma**2
    for t in range(1, t_max):
        x = x_all[t]
        kmax = int(k.max())
        mk = mu[:, : kmax + 1]  # a view; slot kmax is spare (a new context of the largest K)
        valid = np.arange(kmax + 1)[None, :] < k[:, None]
        diff = x - mk
        sq = (diff**2).sum(axis=2) if scales is None else ((diff / scales[t]) ** 2).sum(axis=2)
        # 2. log-weights of the K existing contexts and a new one; p = softmax
        with np.errstate(divide="ignore"):
            log_w = np.where(valid, np.log(m[:, : kmax + 1]) - sq / (2 * var), -np.inf)
        log_w = np.concatenate([log_w, log_a[:, None]], axis=1)
        log_w -= log_w.max(axis=1, keepdims=True)
        w = np.exp(log_w)
        p = w / w.sum(axis=1, keepdims=True)
        p_new = p[:, -1]
        new = p_new > np.where(valid, p[:, :-1], -np.inf).max(axis=1)  # 3. strict
        # 4. mu_k <- mu_k + p_k / (m_k + p_k) (x - mu_k) for every existing context (a new
        # one, m = 0, lands on x itself)
        keep = np.where(valid, p[:, :-1], 0.0)
        denom = m[:, : kmax + 1] + keep
        with np.errstate(invalid="ignore", divide="ignore"):
            step = np.where(denom > 0, keep / denom, 0.0)
        mk += step[..., None] * diff
        mu[new, k[new]] = x
        k = k + new
        # 5. z = the nearest centroid after the update (lowest index on a tie), m_z += 1
        valid = np.arange(kmax + 1)[None, :] < k[:, None]
        near = (
            ((mk - x) ** 2).sum(axis=2)
            if scales is None
            else (((x - mk) / scales[t]) ** 2).sum(axis=2)
        )
        dist = np.where(valid, near, np.inf)
        z[:, t] = dist.argmin(axis=1)
        m[rows, z[:, t]] += 1.0
    return z, k
