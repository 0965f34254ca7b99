"""Context detection alone, without RL training: Table VII (alpha -> K_T) and Fig. 8.

The replay of a run's exploration is :class:`analysis.study.DetectionStudy` and the alpha grids
are :mod:`analysis.grids` (their names stay importable from here). This module finds, per env
and learning seed, the alpha range of every K_T on both grids, caches them, and chooses the
alpha per K_T of the Table III sweeps (:func:`choose_alpha`).

The env's default config (sigma, feature episodes, task sequence) comes from composing the
Hydra config tree. Composing imports the whole platform (torch included), so the composed
values and the detection results are cached under a key that changes when conf/ or the
detection code changes.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from analysis.grids import (
    ALPHA_MAX,
    ALPHA_STEP,
    LOG_ALPHA_MAX,
    LOG_ALPHA_MIN,
    PER_DECADE,
    _sig6,
    decades,
    linear_grid,
    log_grid,
)
from analysis.study import Detection, DetectionStudy
from dacorl.files import write_atomic

REPO = Path(__file__).resolve().parent.parent
CONF = REPO / "conf"
#: sources whose change invalidates cached detection results
_CODE = (
    "dacorl/context",
    "dacorl/tasks.py",
    "dacorl/streams.py",
    "dacorl/envs/base.py",
    "dacorl/envs/navigation.py",
    "dacorl/rollout.py",
)
SEEDS = (0, 1, 2, 3, 4)
#: the task sequence hyperparameters are chosen on; the tables use the env default (0)
SELECTION_TASKS_SEED = 1
CACHE_VERSION = 2  # 2: intervals on the log-alpha grid, the linear grid's beside them
#: the key of ``intervals`` holding the linear-grid intervals (env -> seed -> K -> [lo, hi])
LINEAR = "linear"
#: the analysis sources behind the cached detection results
_OWN = [Path(__file__).resolve().with_name(n) for n in ("detection.py", "study.py", "grids.py")]
__all__ = [
    "ALPHA_MAX",
    "ALPHA_STEP",
    "CACHE_VERSION",
    "LINEAR",
    "LOG_ALPHA_MAX",
    "LOG_ALPHA_MIN",
    "PER_DECADE",
    "SEEDS",
    "SELECTION_TASKS_SEED",
    "Detection",
    "DetectionStudy",
    "choose_alpha",
    "code_key",
    "compose_env_defaults",
    "decades",
    "detection_results",
    "grid_key",
    "linear_grid",
    "log_grid",
]
_REEXPORTED = (_sig6,)  # private, importable from here as before the split


def grid_key() -> str:
    return f"log{LOG_ALPHA_MIN}:{LOG_ALPHA_MAX}x{PER_DECADE}-lin{ALPHA_STEP:g}:{ALPHA_MAX:g}"


def _digest(paths: list[Path]) -> str:
    h = hashlib.sha1()
    for p in paths:
        files = (
            sorted(
                f
                for f in p.rglob("*")
                if f.is_file() and f.suffix in (".py", ".yaml") and "__pycache__" not in f.parts
            )
            if p.is_dir()
            else [p]
        )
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
            out[env] = {
                "context": OmegaConf.to_container(cfg.context),
                "tasks": OmegaConf.to_container(cfg.tasks),
                "env": OmegaConf.to_container(cfg.env),
            }
    GlobalHydra.instance().clear()
    return out


def detection_results(
    envs: list[str], cache_dir: Path | None, seeds: tuple[int, ...] = SEEDS
) -> dict:
    """Env defaults and alpha intervals per env and learning seed, cached by code, conf and
    grids.

    Returns ``{"defaults": {env: {...}}, "intervals": {env: {seed: {K: [lo, hi]}},
    LINEAR: {env: {seed: {K: [lo, hi]}}}}}`` (JSON-shaped: seeds and K as strings): the
    intervals on :func:`log_grid`, and under the key :data:`LINEAR` the same on the paper's
    :func:`linear_grid`.
    """
    # these files too (not in code_key: select.py's feature cache needs no refresh for them)
    key = f"{code_key()}-{_digest(_OWN)}-{grid_key()}-{'_'.join(envs)}-{'_'.join(map(str, seeds))}"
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
        intervals[env] = {
            str(s): {str(k): v for k, v in st.intervals().items()} for s, st in studies.items()
        }
        linear[env] = {
            str(s): {str(k): v for k, v in st.intervals(grid=lin).items()}
            for s, st in studies.items()
        }
    intervals[LINEAR] = linear
    out = {"key": key, "defaults": defaults, "intervals": intervals}
    if file is not None:
        file.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(file, json.dumps(out, indent=1, sort_keys=True))
    return out


def choose_alpha(
    intervals_by_seed: dict[str, dict[str, list[float]]], k: int, grid: np.ndarray | None = None
) -> float | None:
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
    hits = sum(
        ((grid >= lo * (1 - 1e-9)) & (grid <= hi * (1 + 1e-9))).astype(int) for lo, hi in spans
    )
    best = grid[hits == hits.max()]
    ref = intervals_by_seed.get("0", {}).get(str(k)) or spans[0]
    if ref[0] <= 0:
        return float(best[0])  # nearest 0 in log alpha: the lowest
    mid = 0.5 * (np.log10(ref[0]) + np.log10(ref[1]))
    with np.errstate(divide="ignore"):
        dist = np.abs(np.log10(best) - mid)
    return float(best[np.argmin(dist)])
