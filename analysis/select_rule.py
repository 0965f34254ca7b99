"""The blind rule that chooses ``context.sigma`` and ``context.alpha`` (docs/hyperparameters.md):
every grid (sigma, alpha) scored by how probable the detector's partition of the features is
under the detector's own CRP mixture (:func:`partition_score`), and the choice among the best
(:func:`choose_sigma_alpha`). Its check on labelled task sequences and the per-env driver are
:mod:`analysis.select`, which re-exports everything here."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from analysis.detector import detector_assignments

# The rule (docs/hyperparameters.md, "sigma and alpha"): the (sigma, alpha) whose detector
# partition of the selection sequence's features is most probable under the detector's own
# CRP mixture of isotropic Gaussians. Nothing below reads a label or the number of generating
# clusters; labels enter only the reported check (K_T, ARI), after the choice.

#: sigma grid: 10^(k/20), k = -60..10 (0.001 to 3.16)
SIGMA_GRID: tuple[float, ...] = tuple(float(10 ** (k / 20)) for k in range(-60, 11))
#: alpha grid: 10^(k/4), k = -480..4 (1e-120 to 10)
ALPHA_GRID: tuple[float, ...] = tuple(float(10 ** (k / 4)) for k in range(-480, 5))
#: the grid of log a over which the CRP prior of a partition is maximised
_LOG_A = np.arange(-15.0, 10.0 + 1e-9, 0.01)
#: the task sequence (sigma, alpha) are chosen on; the tables use the env default (0)
SELECTION_TASKS_SEED = 1
#: the sequences the choice is checked on (the first is the selection sequence)
CHECK_TASKS_SEEDS: tuple[int, ...] = (1, 0, 2)
LEARNING_SEEDS: tuple[int, ...] = (0, 1, 2, 3, 4)


def gaussian_log_marginal(
    features: np.ndarray, z: np.ndarray, sigma: float | np.ndarray
) -> float | np.ndarray:
    """log p(x | z, sigma, G0): each context's centroid ~ G0 = N(m, tau^2 I) integrated out,
    its features ~ N(mu_k, sigma^2 I); m = the features' mean, tau^2 = max(v - sigma^2, 0)
    with v their per-dimension variance averaged over dimensions. ``sigma`` may be an array
    (one value per entry).

    Per context and dimension the n values are N(m 1, sigma^2 I + tau^2 1 1^T):
    -n/2 log(2 pi sigma^2) - 1/2 log(1 + n tau^2/sigma^2) - S_w / (2 sigma^2)
    - n (ybar - m)^2 / (2 (sigma^2 + n tau^2)), S_w the within-context sum of squares.
    """
    x = np.asarray(features, dtype=np.float64)
    t, d = x.shape
    var = np.asarray(sigma, dtype=np.float64)[..., None] ** 2  # (..., 1)
    tau2 = np.maximum(x.var(axis=0).mean() - var, 0.0)
    mean = x.mean(axis=0)
    _, zi, n = np.unique(np.asarray(z), return_inverse=True, return_counts=True)
    cent = np.zeros((len(n), d))
    np.add.at(cent, zi.ravel(), x)
    cent /= n[:, None]
    s_w = ((x - cent[zi.ravel()]) ** 2).sum()
    b = n * ((cent - mean) ** 2).sum(axis=1)  # (K,)
    occam = 0.5 * d * np.log1p(n * tau2 / var).sum(axis=-1)
    out = (
        -0.5 * t * d * np.log(2 * np.pi * var[..., 0])
        - occam
        - s_w / (2 * var[..., 0])
        - 0.5 * (b / (var + n * tau2)).sum(axis=-1)
    )
    return float(out) if out.ndim == 0 else out


def profile_log_marginal(features: np.ndarray, z: np.ndarray) -> tuple[float, float]:
    """(max over sigma of :func:`gaussian_log_marginal`, the maximising sigma), on the grid
    sqrt(v) 10^(-j/500), j = 0..2000 (ratio 1.005, down to 1e-4 sqrt(v)).

    Above sqrt(v) (tau^2 = 0, one Gaussian for all) the marginal only decreases. A fitted
    sigma, not the grid's: every context a singleton is then exactly as good as one context
    of sigma^2 = v (both are the single Gaussian N(m, v I)), and the CRP prior decides.
    """
    x = np.asarray(features, dtype=np.float64)
    top = math.sqrt(max(float(x.var(axis=0).mean()), 1e-300))
    grid = top * 10 ** (-np.arange(2001) / 500)
    vals = gaussian_log_marginal(x, z, grid)
    j = int(np.argmax(vals))
    return float(vals[j]), float(grid[j])


def crp_log_prior(z: np.ndarray) -> float:
    """max over the concentration a of log CRP(z | a) = K log a + sum_k log (n_k - 1)!
    - sum_{i<T} log(a + i), on the grid ``_LOG_A`` of log a."""
    _, n = np.unique(np.asarray(z), return_counts=True)
    return _crp_max(tuple(sorted(int(c) for c in n)))


@lru_cache(maxsize=65536)
def _crp_max(sizes: tuple[int, ...]) -> float:
    a = np.exp(_LOG_A)
    log_p = len(sizes) * _LOG_A - np.log(a[:, None] + np.arange(sum(sizes))[None, :]).sum(axis=1)
    return float(log_p.max() + sum(math.lgamma(c) for c in sizes))


def partition_score(features: np.ndarray, z: np.ndarray) -> tuple[float, float]:
    """(log p(x, z) under the CRP mixture, sigma and the concentration at their maximum
    likelihood for z; that sigma): :func:`profile_log_marginal` + :func:`crp_log_prior`."""
    g, sigma = profile_log_marginal(features, z)
    return g + crp_log_prior(z), sigma


@dataclass(frozen=True)
class BlindChoice:
    """The (sigma, alpha) the rule picks, with the score surface it picked them from."""

    sigma: float
    alpha: float
    score: float  # mean over the feature sets of the partition score
    fitted_sigma: float  # mean over the feature sets of the best partitions' fitted sigma
    scores: np.ndarray  # (len(sigmas), len(alphas))
    num_contexts: np.ndarray  # (len(sigmas), len(alphas), len(feature_sets)) K_T
    sigmas: tuple[float, ...]
    alphas: tuple[float, ...]
    alpha_range: tuple[float, float]  # the alphas that reach the maximum at the chosen sigma

    @property
    def on_edge(self) -> list[str]:
        """Which grid edges the maximum touches (empty: an interior maximum)."""
        best = np.argwhere(self.scores == self.score)
        lo, hi = self.alpha_range
        return [
            n
            for n, hit in (
                ("lowest sigma", best[:, 0].min() == 0),
                ("highest sigma", best[:, 0].max() == len(self.sigmas) - 1),
                ("lowest alpha", lo == self.alphas[0]),
                ("highest alpha", hi == self.alphas[-1]),
            )
            if hit
        ]


def choose_sigma_alpha(
    feature_sets: Sequence[np.ndarray],
    sigmas: Sequence[float] = SIGMA_GRID,
    alphas: Sequence[float] = ALPHA_GRID,
    scale_sets: Sequence[np.ndarray] | None = None,
) -> BlindChoice:
    """The rule on ``feature_sets`` (one (T, d) sequence per learning seed).

    Every grid (sigma, alpha) is scored by the mean over the feature sets of
    :func:`partition_score` of the detector's partition. Among the settings with the highest
    score: sigma = the one nearest (in log) to the fitted sigma of their partitions, alpha =
    the middle (median grid index) of those at that sigma. Takes features only: no label can
    enter. ``scale_sets``: per feature set the (T, d) scales of ``context.features=
    standardized`` (the detector divides by them step by step; partitions are scored on
    x / scales[-1]).
    """
    sigmas, alphas = tuple(float(s) for s in sigmas), tuple(float(a) for a in alphas)
    scores = np.zeros((len(sigmas), len(alphas)))
    fitted = np.zeros((len(sigmas), len(alphas)))
    ks = np.zeros((len(sigmas), len(alphas), len(feature_sets)), dtype=int)
    for f, x in enumerate(feature_sets):
        seen: dict[bytes, tuple[float, float]] = {}  # partition -> (score, fitted sigma)
        for i, s in enumerate(sigmas):
            scl = None if scale_sets is None else scale_sets[f]
            z, k = detector_assignments(x, s, alphas, scales=scl)
            for j, zj in enumerate(z):
                key = zj.tobytes()  # labels in order of first appearance: canonical
                if key not in seen:
                    seen[key] = partition_score(x if scl is None else x / scl[-1], zj)
                sc, sg = seen[key]
                scores[i, j] += sc / len(feature_sets)
                fitted[i, j] += sg / len(feature_sets)
            ks[i, :, f] = k
    best = scores.max()
    cells = np.argwhere(scores == best)
    target = float(np.mean([fitted[i, j] for i, j in cells]))
    rows = sorted(set(cells[:, 0].tolist()))
    i = min(rows, key=lambda r: (abs(math.log(sigmas[r] / target)), r))
    tied = np.flatnonzero(scores[i] == best)
    j = int(tied[(len(tied) - 1) // 2])
    return BlindChoice(
        sigmas[i],
        alphas[j],
        float(best),
        target,
        scores,
        ks,
        sigmas,
        alphas,
        (alphas[tied[0]], alphas[tied[-1]]),
    )
