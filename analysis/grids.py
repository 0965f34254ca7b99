"""The grids of the concentration alpha that context detection is studied on (Table VII).

Ours: alpha = 0, then 100 points per decade from 1e-120 to 10 (:func:`log_grid`), since at a
sigma of the within-context scale K_T moves over decades of alpha; the paper's linear grid
(0.001 steps in [0, 1], :func:`linear_grid`) is kept beside it.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

#: the paper's alpha grid (Table VII: adjacent intervals 0.001 apart in [0, 1])
ALPHA_STEP = 0.001
ALPHA_MAX = 1.0
#: ours: alpha = 0 and 10**(LOG_ALPHA_MIN + i / PER_DECADE) up to 10**LOG_ALPHA_MAX. At a
#: sigma of the within-context scale the detector needs alphas far below the paper's grid
#: (docs/hyperparameters.md), and K_T changes over decades of alpha, not over 0.001 steps.
LOG_ALPHA_MIN = -120
LOG_ALPHA_MAX = 1
PER_DECADE = 100  # adjacent points a factor 10**0.01 = 1.023 apart


def _sig6(x: float) -> float:
    """x to 6 significant digits: what a config file or a command-line override carries
    (``f"{alpha:g}"``), so that a grid alpha given to a run is the very alpha studied here."""
    return float(f"{x:.6g}")


@lru_cache(maxsize=8)
def log_grid(
    log_min: float = LOG_ALPHA_MIN, log_max: float = LOG_ALPHA_MAX, per_decade: int = PER_DECADE
) -> np.ndarray:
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
