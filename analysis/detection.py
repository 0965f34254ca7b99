"""Context detection alone, without RL training: Table VII (alpha -> K_T) and Fig. 8.

The runner explores each period's task with the ``detection`` stream (dacorl.streams) before
training on it; replaying exactly that here gives the very features (and so the very K_T) a
DaCoRL run of learning seed ``seed`` sees, at any alpha, in well under a second.

Alpha is studied on a log grid (:func:`log_grid`: alpha = 0, then 100 points per decade from
1e-120 to 10), since at a sigma of the within-context scale K_T moves over decades of alpha;
the paper's linear grid (0.001 steps in [0, 1], :func:`linear_grid`) is kept beside it.

The env's default config (sigma, feature episodes, task sequence) comes from composing the
Hydra config tree. Composing imports the whole platform (torch included), so the composed
values and the detection results are cached under a key that changes when conf/ or the
detection code changes.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from dacorl.files import write_atomic

REPO = Path(__file__).resolve().parent.parent
CONF = REPO / "conf"
#: sources whose change invalidates cached detection results
_CODE = ("dacorl/context", "dacorl/tasks.py", "dacorl/streams.py", "dacorl/envs/base.py",
         "dacorl/envs/navigation.py", "dacorl/rollout.py")
#: the paper's alpha grid (Table VII: adjacent intervals 0.001 apart in [0, 1])
ALPHA_STEP = 0.001
ALPHA_MAX = 1.0
#: ours: alpha = 0 and 10**(LOG_ALPHA_MIN + i / PER_DECADE) up to 10**LOG_ALPHA_MAX. At a
#: sigma of the within-context scale the detector needs alphas far below the paper's grid
#: (docs/hyperparameters.md), and K_T changes over decades of alpha, not over 0.001 steps.
LOG_ALPHA_MIN = -120
LOG_ALPHA_MAX = 1
PER_DECADE = 100  # adjacent points a factor 10**0.01 = 1.023 apart
SEEDS = (0, 1, 2, 3, 4)
#: the task sequence hyperparameters are chosen on; the tables use the env default (0)
SELECTION_TASKS_SEED = 1
CACHE_VERSION = 2  # 2: intervals on the log-alpha grid, the linear grid's beside them
#: the key of ``intervals`` holding the linear-grid intervals (env -> seed -> K -> [lo, hi])
LINEAR = "linear"


def _sig6(x: float) -> float:
    """x to 6 significant digits: what a config file or a command-line override carries
    (``f"{alpha:g}"``), so that a grid alpha given to a run is the very alpha studied here."""
    return float(f"{x:.6g}")


@lru_cache(maxsize=8)
def log_grid(log_min: float = LOG_ALPHA_MIN, log_max: float = LOG_ALPHA_MAX,
             per_decade: int = PER_DECADE) -> np.ndarray:
    """alpha = 0 (always K_T = 1), then 10**e for e = log_min, log_min + 1/per_decade, ...,
    log_max, each to 6 significant digits (still strictly increasing). Read-only."""
    n = int(round((log_max - log_min) * per_decade))
    pos = [_sig6(10.0 ** (log_min + i / per_decade)) for i in range(n + 1)]
    grid = np.array([0.0, *pos])
    grid.flags.writeable = False
    return grid


def linear_grid(alpha_max: float = ALPHA_MAX, step: float = ALPHA_STEP) -> np.ndarray:
    """The paper's grid: 0, step, 2 step, ..., alpha_max."""
    return np.round(np.arange(int(round(alpha_max / step)) + 1) * step, 6)


def decades(lo: float, hi: float) -> float:
    """Width of the alpha range [lo, hi] in decades, log10(hi / lo) between the lowest and the
    highest grid point giving the K_T (0: one grid point; inf: the range reaches alpha = 0)."""
    return float("inf") if lo <= 0 else float(np.log10(hi / lo))


def grid_key() -> str:
    return (f"log{LOG_ALPHA_MIN}:{LOG_ALPHA_MAX}x{PER_DECADE}"
            f"-lin{ALPHA_STEP:g}:{ALPHA_MAX:g}")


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
        self.features = np.array([explore(fam, seq.params[i:i + 1], seq.perm, m, rng).features[0]
                                  for i in range(n)])
        self.params, self.labels = seq.params[:n], seq.labels[:n]
        # where the task parameters sit in the (permuted) augmented observation
        self.param_index = np.argsort(seq.perm)[fam.raw_obs_dim:]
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

    def intervals_full_grid(self, k_max: int = 8,
                            grid: np.ndarray | None = None) -> dict[int, list[float]]:
        """Same as :meth:`intervals` evaluating every grid point (no monotonicity assumed: a K
        reached again after a larger one would widen its range over the other's)."""
        grid = log_grid() if grid is None else np.asarray(grid, dtype=float)
        out: dict[int, list[float]] = {}
        for a in grid:
            k = self.k_of(a)
            if k <= k_max:
                lo, hi = out.setdefault(k, [float(a), float(a)])
                out[k] = [min(lo, float(a)), max(hi, float(a))]
        return dict(sorted(out.items()))

    def k_on_grid(self, grid: np.ndarray | None = None) -> np.ndarray:
        """K_T at every point of ``grid`` (default :func:`log_grid`)."""
        grid = log_grid() if grid is None else np.asarray(grid, dtype=float)
        return np.array([self.k_of(a) for a in grid])


def detection_results(envs: list[str], cache_dir: Path | None,
                      seeds: tuple[int, ...] = SEEDS) -> dict:
    """Env defaults and alpha intervals per env and learning seed, cached by code, conf and
    grids.

    Returns ``{"defaults": {env: {...}}, "intervals": {env: {seed: {K: [lo, hi]}},
    LINEAR: {env: {seed: {K: [lo, hi]}}}}}`` (JSON-shaped: seeds and K as strings): the
    intervals on :func:`log_grid`, and under the key :data:`LINEAR` the same on the paper's
    :func:`linear_grid`.
    """
    # this file too (not in code_key: select.py's feature cache needs no refresh for it)
    key = (f"{code_key()}-{_digest([Path(__file__).resolve()])}-{grid_key()}-"
           f"{'_'.join(envs)}-{'_'.join(map(str, seeds))}")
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
    linear: dict[str, dict] = {}
    lin = linear_grid()
    for env, d in defaults.items():
        if d["env"].get("family") != "navigation":
            continue  # Table VII and Fig. 8 are navigation only
        studies = {s: DetectionStudy(d, s) for s in seeds}
        intervals[env] = {str(s): {str(k): v for k, v in st.intervals().items()}
                          for s, st in studies.items()}
        linear[env] = {str(s): {str(k): v for k, v in st.intervals(grid=lin).items()}
                       for s, st in studies.items()}
    intervals[LINEAR] = linear
    out = {"key": key, "defaults": defaults, "intervals": intervals}
    if file is not None:
        file.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(file, json.dumps(out, indent=1, sort_keys=True))
    return out


def choose_alpha(intervals_by_seed: dict[str, dict[str, list[float]]], k: int,
                 grid: np.ndarray | None = None) -> float | None:
    """An alpha of ``grid`` (default :func:`log_grid`, the grid of the intervals) giving
    K_T = k for as many learning seeds as possible; among those, the one nearest (in log
    alpha) the log-middle of seed 0's interval (of the first seed reaching k if seed 0 does
    not). None when no seed reaches k on the grid.

    An interval from alpha = 0 (K_T = 1) has no log-middle: its nearest point is 0 itself,
    which gives K_T = 1 on every seed.
    """
    spans = [v[str(k)] for v in intervals_by_seed.values() if str(k) in v]
    if not spans:
        return None
    grid = log_grid() if grid is None else np.asarray(grid, dtype=float)
    # the ends are grid points (exact in JSON); the slack only absorbs a printed rounding
    hits = sum(((grid >= lo * (1 - 1e-9)) & (grid <= hi * (1 + 1e-9))).astype(int)
               for lo, hi in spans)
    best = grid[hits == hits.max()]
    ref = intervals_by_seed.get("0", {}).get(str(k)) or spans[0]
    if ref[0] <= 0:
        return float(best[0])  # nearest 0 in log alpha: the lowest
    mid = 0.5 * (np.log10(ref[0]) + np.log10(ref[1]))
    with np.errstate(divide="ignore"):
        dist = np.abs(np.log10(best) - mid)
    return float(best[np.argmin(dist)])
