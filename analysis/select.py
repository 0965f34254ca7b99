"""The blind choice of ``context.sigma`` and ``context.alpha`` (docs/hyperparameters.md):
the detector setting whose partition of the selection sequence's features is most probable
under the detector's own CRP mixture, and its check on other task sequences
(``python -m analysis sigmas``).

Which runs feed which table or figure, and the sweep commands that fill missing cells, are
:mod:`analysis.inputs` (:class:`Context`, :func:`rerun_command`); the CRP detector vectorised
over alphas is :mod:`analysis.detector`. Both stay importable from here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Protocol

import numpy as np

from analysis.detector import _detect, detector_assignments
from analysis.inputs import _ORDER, Context, _env_order, _fmt, _order, rerun_command
from analysis.sigma_report import blind_selection_markdown

__all__ = [
    "ALPHA_GRID",
    "CHECK_TASKS_SEEDS",
    "LEARNING_SEEDS",
    "SELECTION_TASKS_SEED",
    "SIGMA_GRID",
    "BlindChoice",
    "Context",
    "blind_selection",
    "blind_selection_markdown",
    "choose_sigma_alpha",
    "crp_log_prior",
    "detection_check",
    "detector_assignments",
    "gaussian_log_marginal",
    "partition_score",
    "profile_log_marginal",
    "rerun_command",
    "select_and_check",
]
#: private helpers importable from here as before the split
_REEXPORTED = (_ORDER, _detect, _env_order, _fmt, _order)


# -- context.sigma and context.alpha, chosen blind --------------------------------------------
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


class _Labelled(Protocol):
    features: np.ndarray
    labels: np.ndarray


def detection_check(
    sequences: Sequence[_Labelled], sigma: float, alpha: float
) -> tuple[list[int], list[float]]:
    """K_T and ARI against the generating labels per sequence, by ``CRPContextDetector``
    itself (reporting only: never an input of the choice)."""
    from dacorl.context import CRPContextDetector
    from dacorl.metrics import adjusted_rand_index

    ks, aris = [], []
    for sq in sequences:
        det = CRPContextDetector(alpha=alpha, sigma=sigma)
        z = [det.assign(x) for x in sq.features]
        ks.append(det.num_contexts)
        aris.append(float(adjusted_rand_index(list(map(int, sq.labels)), z)))
    return ks, aris


def select_and_check(
    selection: Sequence[_Labelled],
    checks: dict[int, Sequence[_Labelled]],
    sigmas: Sequence[float] = SIGMA_GRID,
    alphas: Sequence[float] = ALPHA_GRID,
) -> dict:
    """Choose (sigma, alpha) on the features of ``selection`` (its labels are not read), then
    report K_T and ARI at the choice on every sequence of ``checks`` (tasks seed -> one
    sequence per learning seed)."""
    ch = choose_sigma_alpha([s.features for s in selection], sigmas, alphas)
    out = {
        "sigma": ch.sigma,
        "alpha": ch.alpha,
        "score": ch.score,
        "on_edge": ch.on_edge,
        "alpha_range": list(ch.alpha_range),
        "fitted_sigma": ch.fitted_sigma,
        "dim": int(np.asarray(selection[0].features).shape[1]),
        "check": {},
    }
    for ts, seqs in checks.items():
        ks, aris = detection_check(seqs, ch.sigma, ch.alpha)
        out["check"][str(ts)] = {
            "K_T": ks,
            "ari": aris,
            "K_T_mean": float(np.mean(ks)),
            "ari_mean": float(np.mean(aris)),
        }
    # the profile: the best alpha per sigma (how sharp the choice is)
    j = ch.scores.argmax(axis=1)
    out["profile"] = [
        {
            "sigma": s,
            "alpha": ch.alphas[jj],
            "score": float(ch.scores[i, jj]),
            "K_T_mean": float(ch.num_contexts[i, jj].mean()),
        }
        for i, (s, jj) in enumerate(zip(ch.sigmas, j, strict=True))
    ]
    return out


def _studies(
    env_defaults: dict, tasks_seed: int, seeds: Sequence[int], cache_dir: Path | None
) -> list[_Labelled]:
    """The detector's features of ``tasks_seed`` per learning seed (DetectionStudy), cached
    under ``cache_dir`` by the detection code and conf digest."""
    import copy

    from analysis.detection import DetectionStudy, code_key

    d = copy.deepcopy(env_defaults)
    d["tasks"]["seed"] = tasks_seed
    out: list[_Labelled] = []
    for s in seeds:
        f = None
        if cache_dir is not None:
            f = Path(cache_dir) / f"features-{d['env']['name']}-t{tasks_seed}-s{s}-{code_key()}.npz"
        cached = _cached_features(f) if f is not None else None
        if cached is not None:
            out.append(cached)
            continue
        st = DetectionStudy(d, s)
        out.append(_Features(st.features, st.labels))
        if f is not None:
            f.parent.mkdir(parents=True, exist_ok=True)
            np.savez(f, features=st.features, labels=st.labels)
    return out


@dataclass(frozen=True)
class _Features:
    features: np.ndarray
    labels: np.ndarray


def _cached_features(f: Path) -> _Features | None:
    """Features cached by :func:`_studies` (plain arrays: nothing is unpickled), or None."""
    try:
        with np.load(f, allow_pickle=False) as z:
            return _Features(z["features"], z["labels"])
    except (OSError, ValueError, KeyError, AttributeError):  # absent, damaged or foreign
        return None


def blind_selection(
    env_defaults: dict[str, dict],
    tasks_seeds: Sequence[int] = CHECK_TASKS_SEEDS,
    seeds: Sequence[int] = LEARNING_SEEDS,
    cache_dir: Path | None = None,
    sigmas: Sequence[float] = SIGMA_GRID,
    alphas: Sequence[float] = ALPHA_GRID,
) -> list[dict]:
    """The rule per env on the selection sequence ``tasks_seeds[0]``, checked on all of them."""
    import time

    rows = []
    for env, d in env_defaults.items():
        t0 = time.perf_counter()
        seqs = {ts: _studies(d, ts, seeds, cache_dir) for ts in tasks_seeds}
        t1 = time.perf_counter()
        row = select_and_check(seqs[tasks_seeds[0]], seqs, sigmas, alphas)
        row.update(
            env=env,
            selection_tasks_seed=tasks_seeds[0],
            seeds=list(seeds),
            current={"sigma": float(d["context"]["sigma"]), "alpha": float(d["context"]["alpha"])},
            seconds={"features": round(t1 - t0, 1), "rule": round(time.perf_counter() - t1, 1)},
        )
        rows.append(row)
    return rows
