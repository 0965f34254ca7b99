"""Context detection alone, without RL training: Table VII (alpha -> K_T) and Fig. 8.

The runner explores each period's task with ``np.random.default_rng([seed, 2])`` before
training on it; replaying exactly that here gives the very features (and so the very K_T) a
DaCoRL run of learning seed ``seed`` sees, at any alpha, in well under a second.

The env's default config (sigma, feature episodes, task sequence) comes from composing the
Hydra config tree. Composing imports the whole platform (torch included), so the composed
values and the detection results are cached under a key that changes when conf/ or the
detection code changes.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
CONF = REPO / "conf"
#: sources whose change invalidates cached detection results
_CODE = ("dacorl/context", "dacorl/tasks.py", "dacorl/envs/base.py", "dacorl/envs/navigation.py",
         "dacorl/rollout.py")
ALPHA_STEP = 0.001  # the paper's resolution (Table VII: adjacent intervals 0.001 apart)
ALPHA_MAX = 1.0
SEEDS = (0, 1, 2, 3, 4)
CACHE_VERSION = 1


def _digest(paths: list[Path]) -> str:
    h = hashlib.sha1()
    for p in paths:
        files = sorted(f for f in p.rglob("*") if f.is_file() and f.suffix in (".py", ".yaml")
                       and "__pycache__" not in f.parts) if p.is_dir() else [p]
        for f in files:
            if f.exists():
                h.update(f.relative_to(REPO).as_posix().encode())
                h.update(f.read_bytes())
    return h.hexdigest()[:16]


def code_key() -> str:
    return _digest([REPO / p for p in _CODE] + [CONF, REPO / "dacorl/config.py"])


def compose_env_defaults(envs: list[str]) -> dict[str, dict]:
    """Per env with an option file in conf/env: the context and tasks config a run of it gets
    by default (``python launch/train.py env=<env>``)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    from dacorl.config import register_configs

    register_configs()
    out = {}
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        for env in envs:
            if not (CONF / "env" / f"{env}.yaml").exists():
                continue
            cfg = compose("config", overrides=[f"env={env}"])
            out[env] = {"context": OmegaConf.to_container(cfg.context),
                        "tasks": OmegaConf.to_container(cfg.tasks),
                        "env": OmegaConf.to_container(cfg.env)}
    GlobalHydra.instance().clear()
    return out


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
        from dacorl.context import explore
        from dacorl.envs import make_family
        from dacorl.tasks import build_task_sequence

        t, c = env_defaults["tasks"], env_defaults["context"]
        self.sigma = float(c["sigma"])
        fam = make_family(_AttrDict(env_defaults["env"]))
        seq = build_task_sequence(fam, seed=t["seed"], num_tasks=t["num_tasks"],
                                  cluster_sizes=list(t["cluster_sizes"]),
                                  num_unseen=t["num_unseen"], cluster_std=t["cluster_std"],
                                  min_center_distance=t["min_center_distance"])
        rng = np.random.default_rng([seed, 2])  # the runner's context-detection stream
        m = int(c["feature_episodes"])
        # one task at a time, in period order, as the runner does: same draws, same features
        # (a shorter run faces the first num_tasks tasks of the same sequence)
        n = seq.num_tasks if num_tasks is None else min(num_tasks, seq.num_tasks)
        self.features = np.array([explore(fam, seq.params[i:i + 1], seq.perm, m, rng).features[0]
                                  for i in range(n)])
        self.params, self.labels = seq.params[:n], seq.labels[:n]
        # where the task parameters sit in the (permuted) augmented observation
        self.param_index = np.argsort(seq.perm)[fam.raw_obs_dim:]
        self._k: dict[int, int] = {}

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

    def k_at(self, i: int) -> int:
        """K_T at alpha = i * ALPHA_STEP (memoised)."""
        if i not in self._k:
            self._k[i] = self.detect(round(i * ALPHA_STEP, 6)).num_contexts
        return self._k[i]

    def intervals(self, k_max: int = 8, alpha_max: float = ALPHA_MAX) -> dict[int, list[float]]:
        """K -> [lowest, highest] alpha on the ALPHA_STEP grid in [0, alpha_max] giving K.

        Bisection over the grid, assuming K_T non-decreasing in alpha (a larger alpha makes a
        new context likelier at every step; observed on every env and seed tried, and checked
        against the full grid in the tests): only the transition points are evaluated.
        """
        n = int(round(alpha_max / ALPHA_STEP))
        out: dict[int, list[float]] = {}

        def mark(i: int, j: int) -> None:
            # grid points i..j inclusive have K between k_at(i) and k_at(j)
            ki, kj = self.k_at(i), self.k_at(j)
            if ki > k_max:
                return
            if ki == kj:
                lo, hi = out.setdefault(ki, [i, j])
                out[ki] = [min(lo, i), max(hi, j)]
                return
            if j - i == 1:
                for k, p in ((ki, i), (kj, j)):
                    if k <= k_max:
                        lo, hi = out.setdefault(k, [p, p])
                        out[k] = [min(lo, p), max(hi, p)]
                return
            mid = (i + j) // 2
            mark(i, mid)
            mark(mid, j)

        mark(0, n)
        return {k: [round(lo * ALPHA_STEP, 6), round(hi * ALPHA_STEP, 6)]
                for k, (lo, hi) in sorted(out.items())}

    def intervals_full_grid(self, k_max: int = 8,
                            alpha_max: float = ALPHA_MAX) -> dict[int, list[float]]:
        """Same as :meth:`intervals` evaluating every grid point (no monotonicity assumed)."""
        out: dict[int, list[float]] = {}
        for i in range(int(round(alpha_max / ALPHA_STEP)) + 1):
            k = self.k_at(i)
            if k <= k_max:
                lo, hi = out.setdefault(k, [i, i])
                out[k] = [min(lo, i), max(hi, i)]
        return {k: [round(lo * ALPHA_STEP, 6), round(hi * ALPHA_STEP, 6)]
                for k, (lo, hi) in sorted(out.items())}


class _AttrDict(dict):
    __getattr__ = dict.__getitem__


def detection_results(envs: list[str], cache_dir: Path | None,
                      seeds: tuple[int, ...] = SEEDS) -> dict:
    """Env defaults and alpha intervals per env and learning seed, cached by code and conf.

    Returns ``{"defaults": {env: {...}}, "intervals": {env: {seed: {K: [lo, hi]}}}}``
    (JSON-shaped: seeds and K as strings).
    """
    key = f"{code_key()}-{'_'.join(envs)}-{'_'.join(map(str, seeds))}"
    file = None if cache_dir is None else Path(cache_dir) / f"detection-v{CACHE_VERSION}.json"
    if file is not None and file.exists():
        try:
            cached = json.loads(file.read_text())
            if cached.get("key") == key:
                return cached
        except ValueError:
            pass
    defaults = compose_env_defaults(envs)
    intervals: dict[str, dict] = {}
    for env, d in defaults.items():
        if d["env"].get("family") != "navigation":
            continue  # Table VII and Fig. 8 are navigation only
        intervals[env] = {str(s): {str(k): v for k, v in
                                   DetectionStudy(d, s).intervals().items()} for s in seeds}
    out = {"key": key, "defaults": defaults, "intervals": intervals}
    if file is not None:
        file.parent.mkdir(parents=True, exist_ok=True)
        tmp = file.with_suffix(".tmp")
        tmp.write_text(json.dumps(out, indent=1, sort_keys=True))
        os.replace(tmp, file)
    return out


def choose_alpha(intervals_by_seed: dict[str, dict[str, list[float]]], k: int) -> float | None:
    """An alpha giving K_T = k for as many learning seeds as possible (ties: the one nearest
    the middle of seed 0's interval), or None when no seed reaches k in [0, ALPHA_MAX]."""
    spans = [v[str(k)] for v in intervals_by_seed.values() if str(k) in v]
    if not spans:
        return None
    grid = np.round(np.arange(0, ALPHA_MAX + ALPHA_STEP / 2, ALPHA_STEP), 6)
    hits = sum(((grid >= lo - 1e-9) & (grid <= hi + 1e-9)).astype(int) for lo, hi in spans)
    best = grid[hits == hits.max()]
    ref = intervals_by_seed.get("0", {}).get(str(k)) or spans[0]
    mid = (ref[0] + ref[1]) / 2
    return float(best[np.argmin(np.abs(best - mid))])


#: the sigma grid of the selection rule (:func:`sigma_selection`)
SIGMA_GRID = (0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5)
#: the task sequence hyperparameters are chosen on; the tables use the env default (0)
SELECTION_TASKS_SEED = 1


def sigma_selection(env_defaults: dict[str, dict], sigmas=SIGMA_GRID,
                    tasks_seed: int = SELECTION_TASKS_SEED, seeds=SEEDS) -> list[dict]:
    """The rule behind each env's ``context.sigma``, by context detection alone.

    On the selection task sequence ``tasks_seed`` (not the tables' sequence), for each sigma:
    the mean over learning seeds of the width of the alpha interval (0.001 grid) that gives
    K_T = the number of generating clusters, and K_T and ARI at the env's default alpha.
    The rule picks the sigma with the widest interval: the one whose detector is least
    sensitive to alpha around the true structure. No return of any method enters it.
    """
    import copy

    from dacorl.metrics import adjusted_rand_index

    rows = []
    for env, d in env_defaults.items():
        alpha = float(d["context"]["alpha"])
        dd = copy.deepcopy(d)
        dd["tasks"]["seed"] = tasks_seed
        studies = [DetectionStudy(dd, s) for s in seeds]  # features once per learning seed
        k_true = len(set(studies[0].labels.tolist()))
        for sigma in sigmas:
            widths, ks, aris = [], [], []
            for st in (s.with_sigma(sigma) for s in studies):
                lo_hi = st.intervals(k_max=k_true).get(k_true)
                widths.append(0.0 if lo_hi is None else round(lo_hi[1] - lo_hi[0] + ALPHA_STEP, 6))
                det = st.detect(alpha)
                ks.append(det.num_contexts)
                aris.append(adjusted_rand_index(st.labels.tolist(), det.assignments.tolist()))
            rows.append({"env": env, "tasks_seed": tasks_seed, "sigma": sigma,
                         "true_K": k_true, "width": float(np.mean(widths)),
                         "alpha": alpha, "K_T": ks, "ari": float(np.mean(aris))})
    for env in {r["env"] for r in rows}:
        mine = [r for r in rows if r["env"] == env]
        best = max(mine, key=lambda r: (r["width"], -abs(r["sigma"] - 0.25)))
        for r in mine:
            r["chosen"] = r is best
        cur = float(env_defaults[env]["context"]["sigma"])
        for r in mine:
            r["default"] = bool(np.isclose(r["sigma"], cur))
    return rows


def sigma_selection_markdown(rows: list[dict]) -> str:
    envs = list(dict.fromkeys(r["env"] for r in rows))
    ts = rows[0]["tasks_seed"] if rows else SELECTION_TASKS_SEED
    lines = ["# Choosing context.sigma by context detection alone", "",
             f"Selection task sequence tasks.seed={ts} (the tables use tasks.seed=0); learning "
             f"seeds {', '.join(map(str, SEEDS))}. *width*: mean width of the alpha interval "
             "that gives K_T = the number of generating clusters; the rule takes the widest "
             "(**bold**). K_T and ARI at the default alpha. `*` marks the value in conf/env. "
             "Written by `python -m analysis sigmas`.", ""]
    for env in envs:
        mine = [r for r in rows if r["env"] == env]
        lines += [f"## {env} (true K = {mine[0]['true_K']}, alpha {mine[0]['alpha']:g})", "",
                  "| sigma | width | K_T per seed | ARI |", "|--:|--:|:--|--:|"]
        for r in mine:
            s = f"{r['sigma']:g}" + (" *" if r["default"] else "")
            w = f"{r['width']:.3f}"
            if r["chosen"]:
                s, w = f"**{s}**", f"**{w}**"
            lines.append(f"| {s} | {w} | {', '.join(map(str, r['K_T']))} | {r['ari']:.2f} |")
        lines.append("")
    return "\n".join(lines)
