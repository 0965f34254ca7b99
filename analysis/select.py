"""Which runs feed which table or figure, the sweep commands that fill missing cells, and the
blind choice of ``context.sigma`` and ``context.alpha`` (docs/hyperparameters.md)."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Protocol

import numpy as np
import pandas as pd

from analysis.style import (
    ALL_METHODS,
    DEFAULT_HEAD_INIT,
    ENVS,
    FIG7_EXPERIMENT,
    HEAD_INITS,
    MAIN_EXPERIMENT,
    PROTOCOL_RANK,
    TABLE3_EXPERIMENT,
)


@dataclass
class Context:
    """Everything the tables and figures are built from."""

    runs: pd.DataFrame  # RunSet.runs
    defaults: dict[str, dict]  # env -> composed default config (context, tasks, env)
    intervals: dict[str, dict]  # env -> seed -> K -> [lo, hi] (Table VII)
    protocol: str | None = None  # forced protocol (else the best one present per table)
    missing: dict[str, set] = field(default_factory=dict)  # command key -> values

    def default_alpha(self, env: str) -> float | None:
        d = self.defaults.get(env)
        return None if d is None else float(d["context"]["alpha"])

    def default_tasks_seed(self, env: str) -> int | None:
        d = self.defaults.get(env)
        return None if d is None else int(d["tasks"]["seed"])

    # -- run selection ---------------------------------------------------------------------
    def _base(self, envs: Iterable[str]) -> pd.DataFrame:
        r = self.runs
        if r.empty:
            return r
        r = r[r["env"].isin(list(envs))]
        keep = []
        for _, row in r.iterrows():
            ts = self.default_tasks_seed(row["env"])
            keep.append(ts is None or row["tasks_seed"] == ts)
        return r[keep] if len(r) else r

    def pick_protocol(self, r: pd.DataFrame) -> str:
        """The forced protocol, else the most faithful one that has any of the runs ``r``
        (all candidates of a group of tables, so the tables of one group agree)."""
        if self.protocol:
            return self.protocol
        present = set(r["protocol"]) if not r.empty else set()
        for p in PROTOCOL_RANK:
            if p in present:
                return p
        return sorted(present)[0] if present else PROTOCOL_RANK[0]

    def main_runs(self, envs: Iterable[str]) -> tuple[pd.DataFrame, str]:
        """The main comparison (Tables I, II, IV-VI, VIII; Figs. 3-6): every method with the
        default head init; DaCoRL at the env's default alpha (other alphas are Table III's)."""
        r = self._base(ENVS)  # the protocol is chosen over navigation and MuJoCo together
        if not r.empty:
            r = r[r["head_init"] == DEFAULT_HEAD_INIT]
            alpha_ok = [row["method"] != "dacorl" or self.default_alpha(row["env"]) is None
                        or math.isclose(row["alpha"], self.default_alpha(row["env"]))
                        for _, row in r.iterrows()]
            r = r[alpha_ok] if len(r) else r
        p = self.pick_protocol(r)
        if r.empty:
            return r, p
        return r[(r["protocol"] == p) & r["env"].isin(list(envs))], p

    def contexts_runs(self, envs: Iterable[str]) -> tuple[pd.DataFrame, str]:
        """Table III / Fig. 9: DaCoRL with the default head init at any alpha, grouped by K_T."""
        r = self._base(envs)
        if not r.empty:
            r = r[(r["method"] == "dacorl") & (r["head_init"] == DEFAULT_HEAD_INIT)]
            # alphas that form the same contexts run the same computation (alpha acts only
            # through the assignments): such runs are one experiment and count once, the
            # lowest alpha's kept. Identical results to the last bit identify them.
            same = ["env", "seed", "protocol", "tasks_seed", "num_tasks", "num_contexts",
                    "R_bar_ave", "forgetting", "ari"]
            same = [c for c in same if c in r.columns]
            r = r.sort_values(["alpha", "path"]).drop_duplicates(same).sort_index()
        p = self.pick_protocol(r)
        return (r[r["protocol"] == p] if not r.empty else r), p

    def head_init_runs(self, envs: Iterable[str]) -> tuple[pd.DataFrame, str]:
        """Fig. 7: DaCoRL at the default alpha, every head init."""
        r = self._base(envs)
        if not r.empty:
            r = r[r["method"] == "dacorl"]
            alpha_ok = [self.default_alpha(row["env"]) is None
                        or math.isclose(row["alpha"], self.default_alpha(row["env"]))
                        for _, row in r.iterrows()]
            r = r[alpha_ok] if len(r) else r
        p = self.pick_protocol(r)
        return (r[r["protocol"] == p] if not r.empty else r), p

    # -- what is missing ---------------------------------------------------------------------
    def need_main(self, env: str, method: str, protocol: str) -> None:
        self.missing.setdefault((MAIN_EXPERIMENT[env], protocol, "env", env, "method"),
                                set()).add(method)

    def need_alpha(self, env: str, alpha: float, protocol: str) -> None:
        self.missing.setdefault((TABLE3_EXPERIMENT[env], protocol, None, None, "context.alpha"),
                                set()).add(alpha)

    def need_head_init(self, env: str, head_init: str, protocol: str) -> None:
        self.missing.setdefault((FIG7_EXPERIMENT, protocol, "env", env, "head_init"),
                                set()).add(head_init)

    def commands(self) -> list[str]:
        """One sweep command per (experiment, protocol, fixed key): the runs that fill every
        missing cell, and no others (the swept key lists only what is missing)."""
        # fixed values missing the very same swept values share one command (still exact:
        # the product of the two lists is what is missing)
        merged: dict[tuple, list] = {}
        for (exp, protocol, fkey, fval, skey), vals in self.missing.items():
            swept = ",".join(_fmt(v) for v in sorted(vals, key=_order))
            merged.setdefault((exp, protocol, fkey, skey, swept), []).append(fval)
        out = []
        for (exp, protocol, fkey, skey, swept), fvals in merged.items():
            parts = ["python launch/train.py -m", f"+experiment={exp}", f"protocol={protocol}"]
            if fkey is not None:
                parts.append(f"{fkey}={','.join(sorted(fvals, key=_env_order))}")
            parts.append(f"{skey}={swept}")
            out.append(" ".join(parts))
        return sorted(out)


_ORDER = {**{m: i for i, m in enumerate(ALL_METHODS)},
          **{h: i for i, h in enumerate(HEAD_INITS)}}


def _order(v):
    return (_ORDER.get(v, 99), v) if isinstance(v, str) else (0, v)


def _env_order(e: str) -> tuple[int, str]:
    return (ENVS.index(e) if e in ENVS else 99, e)


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def rerun_command(row: pd.Series) -> str:
    """The command that runs a partial run again from scratch (same options, same place when
    it came from an experiment sweep under <runs>/<experiment>/...)."""
    exp = row["path"].split("/", 1)[0]
    known = set(MAIN_EXPERIMENT.values()) | set(TABLE3_EXPERIMENT.values()) | {FIG7_EXPERIMENT}
    opts = [f"protocol={row['protocol']}", f"env={row['env']}", f"method={row['method']}",
            f"seed={row['seed']}", f"head_init={row['head_init']}",
            f"context.alpha={_fmt(float(row['alpha']))}"]
    if exp in known:
        return " ".join(["python launch/train.py -m", f"+experiment={exp}", *opts])
    return " ".join(["python launch/train.py", *opts])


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


def detector_assignments(features: np.ndarray, sigma: float, alphas: Sequence[float],
                         chunk: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """(z, K): the assignments (A, T) and the number of contexts (A,) that
    ``CRPContextDetector(alpha, sigma)`` gives over ``features`` (T, d), for every alpha.

    SPEC 2.2, steps 1-5, vectorised over the alphas (``chunk`` at a time); tested to give the
    detector's very assignments.
    """
    x_all = np.asarray(features, dtype=np.float64)
    a = np.asarray(alphas, dtype=np.float64)
    if (a < 0).any():
        raise ValueError("alphas must be >= 0")
    parts = [_detect(x_all, sigma, a[i:i + chunk]) for i in range(0, len(a), chunk)]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def _detect(x_all: np.ndarray, sigma: float, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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
        mk = mu[:, :kmax + 1]  # a view; slot kmax is spare (a new context of the largest K)
        valid = np.arange(kmax + 1)[None, :] < k[:, None]
        diff = x - mk
        sq = (diff**2).sum(axis=2)
        # 2. log-weights of the K existing contexts and a new one; p = softmax
        with np.errstate(divide="ignore"):
            log_w = np.where(valid, np.log(m[:, :kmax + 1]) - sq / (2 * var), -np.inf)
        log_w = np.concatenate([log_w, log_a[:, None]], axis=1)
        log_w -= log_w.max(axis=1, keepdims=True)
        w = np.exp(log_w)
        p = w / w.sum(axis=1, keepdims=True)
        p_new = p[:, -1]
        new = p_new > np.where(valid, p[:, :-1], -np.inf).max(axis=1)  # 3. strict
        # 4. mu_k <- mu_k + p_k / (m_k + p_k) (x - mu_k) for every existing context (a new
        # one, m = 0, lands on x itself)
        keep = np.where(valid, p[:, :-1], 0.0)
        denom = m[:, :kmax + 1] + keep
        with np.errstate(invalid="ignore", divide="ignore"):
            step = np.where(denom > 0, keep / denom, 0.0)
        mk += step[..., None] * diff
        mu[new, k[new]] = x
        k = k + new
        # 5. z = the nearest centroid after the update (lowest index on a tie), m_z += 1
        valid = np.arange(kmax + 1)[None, :] < k[:, None]
        dist = np.where(valid, ((mk - x) ** 2).sum(axis=2), np.inf)
        z[:, t] = dist.argmin(axis=1)
        m[rows, z[:, t]] += 1.0
    return z, k


def gaussian_log_marginal(features: np.ndarray, z: np.ndarray,
                          sigma: float | np.ndarray) -> float | np.ndarray:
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
    out = (-0.5 * t * d * np.log(2 * np.pi * var[..., 0]) - occam - s_w / (2 * var[..., 0])
           - 0.5 * (b / (var + n * tau2)).sum(axis=-1))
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
        return [n for n, hit in (("lowest sigma", best[:, 0].min() == 0),
                                 ("highest sigma", best[:, 0].max() == len(self.sigmas) - 1),
                                 ("lowest alpha", lo == self.alphas[0]),
                                 ("highest alpha", hi == self.alphas[-1])) if hit]


def choose_sigma_alpha(feature_sets: Sequence[np.ndarray],
                       sigmas: Sequence[float] = SIGMA_GRID,
                       alphas: Sequence[float] = ALPHA_GRID) -> BlindChoice:
    """The rule on ``feature_sets`` (one (T, d) sequence per learning seed).

    Every grid (sigma, alpha) is scored by the mean over the feature sets of
    :func:`partition_score` of the detector's partition. Among the settings with the highest
    score: sigma = the one nearest (in log) to the fitted sigma of their partitions, alpha =
    the middle (median grid index) of those at that sigma. Takes features only: no label can
    enter.
    """
    sigmas, alphas = tuple(float(s) for s in sigmas), tuple(float(a) for a in alphas)
    scores = np.zeros((len(sigmas), len(alphas)))
    fitted = np.zeros((len(sigmas), len(alphas)))
    ks = np.zeros((len(sigmas), len(alphas), len(feature_sets)), dtype=int)
    for f, x in enumerate(feature_sets):
        seen: dict[bytes, tuple[float, float]] = {}  # partition -> (score, fitted sigma)
        for i, s in enumerate(sigmas):
            z, k = detector_assignments(x, s, alphas)
            for j, zj in enumerate(z):
                key = zj.tobytes()  # labels in order of first appearance: canonical
                if key not in seen:
                    seen[key] = partition_score(x, zj)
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
    return BlindChoice(sigmas[i], alphas[j], float(best), target, scores, ks, sigmas, alphas,
                       (alphas[tied[0]], alphas[tied[-1]]))


class _Labelled(Protocol):
    features: np.ndarray
    labels: np.ndarray


def detection_check(sequences: Sequence[_Labelled], sigma: float,
                    alpha: float) -> tuple[list[int], list[float]]:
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


def select_and_check(selection: Sequence[_Labelled],
                     checks: dict[int, Sequence[_Labelled]],
                     sigmas: Sequence[float] = SIGMA_GRID,
                     alphas: Sequence[float] = ALPHA_GRID) -> dict:
    """Choose (sigma, alpha) on the features of ``selection`` (its labels are not read), then
    report K_T and ARI at the choice on every sequence of ``checks`` (tasks seed -> one
    sequence per learning seed)."""
    ch = choose_sigma_alpha([s.features for s in selection], sigmas, alphas)
    out = {"sigma": ch.sigma, "alpha": ch.alpha, "score": ch.score, "on_edge": ch.on_edge,
           "alpha_range": list(ch.alpha_range), "fitted_sigma": ch.fitted_sigma,
           "dim": int(np.asarray(selection[0].features).shape[1]), "check": {}}
    for ts, seqs in checks.items():
        ks, aris = detection_check(seqs, ch.sigma, ch.alpha)
        out["check"][str(ts)] = {"K_T": ks, "ari": aris, "K_T_mean": float(np.mean(ks)),
                                 "ari_mean": float(np.mean(aris))}
    # the profile: the best alpha per sigma (how sharp the choice is)
    j = ch.scores.argmax(axis=1)
    out["profile"] = [{"sigma": s, "alpha": ch.alphas[jj], "score": float(ch.scores[i, jj]),
                       "K_T_mean": float(ch.num_contexts[i, jj].mean())}
                      for i, (s, jj) in enumerate(zip(ch.sigmas, j, strict=True))]
    return out


def _studies(env_defaults: dict, tasks_seed: int, seeds: Sequence[int],
             cache_dir: Path | None) -> list[_Labelled]:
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
        if f is not None and f.exists():
            z = np.load(f)
            out.append(_Features(z["features"], z["labels"]))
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


def blind_selection(env_defaults: dict[str, dict], tasks_seeds: Sequence[int] = CHECK_TASKS_SEEDS,
                    seeds: Sequence[int] = LEARNING_SEEDS, cache_dir: Path | None = None,
                    sigmas: Sequence[float] = SIGMA_GRID,
                    alphas: Sequence[float] = ALPHA_GRID) -> list[dict]:
    """The rule per env on the selection sequence ``tasks_seeds[0]``, checked on all of them."""
    import time

    rows = []
    for env, d in env_defaults.items():
        t0 = time.perf_counter()
        seqs = {ts: _studies(d, ts, seeds, cache_dir) for ts in tasks_seeds}
        t1 = time.perf_counter()
        row = select_and_check(seqs[tasks_seeds[0]], seqs, sigmas, alphas)
        row.update(env=env, selection_tasks_seed=tasks_seeds[0], seeds=list(seeds),
                   current={"sigma": float(d["context"]["sigma"]),
                            "alpha": float(d["context"]["alpha"])},
                   seconds={"features": round(t1 - t0, 1),
                            "rule": round(time.perf_counter() - t1, 1)})
        rows.append(row)
    return rows


def blind_selection_markdown(rows: list[dict]) -> str:
    """The per-env table of docs/hyperparameters.md ("sigma and alpha")."""
    if not rows:
        return ""
    ts = [str(t) for t in rows[0]["check"]]
    head = " | ".join(f"K_T / ARI (tasks.seed {t})" for t in ts)
    lines = [f"Chosen on tasks.seed={rows[0]['selection_tasks_seed']}, features only: the "
             "detector setting whose partition is most probable under its own CRP mixture "
             "(docs/hyperparameters.md). Learning seeds "
             f"{', '.join(map(str, rows[0]['seeds']))}; K_T and ARI are means over them at the "
             "chosen (sigma, alpha), reported, never used. *s*: the mixture's fitted scale; "
             "*alpha range*: the alphas tied at the maximum. Written by "
             "`python -m analysis sigmas`.",
             "", f"| env | dim | sigma | s | alpha | alpha range | {head} |",
             "|:--|--:|--:|--:|--:|:--|" + "--:|" * len(ts)]
    for r in rows:
        cells = " | ".join(f"{r['check'][t]['K_T_mean']:.1f} / {r['check'][t]['ari_mean']:.2f}"
                           for t in ts)
        edge = f" (edge: {', '.join(r['on_edge'])})" if r["on_edge"] else ""
        lo, hi = r["alpha_range"]
        lines.append(f"| {r['env']} | {r['dim']} | {r['sigma']:.3g} | {r['fitted_sigma']:.3g} "
                     f"| {r['alpha']:.3g}{edge} | {lo:.2g} - {hi:.2g} | {cells} |")
    lines += ["", "K_T per learning seed:", ""]
    for r in rows:
        per = "; ".join(f"tasks.seed {t}: {', '.join(map(str, r['check'][t]['K_T']))}"
                        for t in ts)
        lines.append(f"- {r['env']}: {per}")
    return "\n".join(lines) + "\n"
