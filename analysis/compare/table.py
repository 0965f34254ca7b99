"""The numbers the recording shows: the mean over seeds at each test with its 95% interval, and
the final metrics table (per method, then per run)."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from analysis.compare.runs import Run


def band(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per column of ``x`` (seeds x points, NaN where a seed has no value): the tables' 95%
    interval of the mean (``analysis.stats.t_interval``, Student t) over the seeds that have a
    value; NaN where fewer than two have one."""
    from analysis.stats import t_interval

    lo = np.full(x.shape[1], np.nan)
    hi = np.full(x.shape[1], np.nan)
    for c in range(x.shape[1]):
        v = x[~np.isnan(x[:, c]), c]
        if len(v) > 1:
            lo[c], hi[c] = t_interval(v)
    return lo, hi


def aggregate(runs: list[Run], metric: str):
    """(iterations, mean, lo, hi, n) over the runs at each test any of them reached."""
    gi = np.unique(np.concatenate([r.gi for r in runs])) if runs else np.array([], int)
    x = np.full((len(runs), len(gi)), np.nan)
    for i, r in enumerate(runs):
        x[i, np.searchsorted(gi, r.gi)] = r.values[metric]
    n = (~np.isnan(x)).sum(axis=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a test no run reached: dropped
        mean = np.nanmean(x, axis=0)
    lo, hi = band(x)
    keep = n > 0
    return gi[keep], mean[keep], lo[keep], hi[keep], n[keep]


def _fmt(v, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return f"{v:.{digits}g}" if isinstance(v, float) else str(v)


def _cell(values: list[float]) -> str:
    from analysis.stats import make_cell

    c = make_cell(values, list(range(len(values))), [False] * len(values), [""] * len(values))
    if not c.n:
        return "-"
    if c.n == 1:
        return _fmt(c.mean)
    lo, hi = c.ci95()
    return f"{_fmt(c.mean)} [{_fmt(lo)}, {_fmt(hi)}]"


def _common_root(paths: list[Path]) -> Path | None:
    import os

    try:
        return Path(os.path.commonpath([str(p.resolve()) for p in paths]))
    except ValueError:  # on different drives
        return None


#: the final metrics table's columns: (key, header)
_COLS = [
    ("R_bar_ave", "R-bar_ave"),
    ("R_ave", "final R_ave"),
    ("forgetting", "forgetting"),
    ("num_contexts", "K_T"),
    ("ari", "ARI"),
    ("generalization", "generalization"),
]


def _final(r: Run, key: str):
    """The run's final value of ``key``: its summary's, else its last flushed test's."""
    s = r.summary or {}
    if key == "R_bar_ave":
        return s.get(key, r.values["R_bar_ave"][-1] if r.gi.size else math.nan)
    if key == "R_ave":
        return r.values["R_ave"][-1] if r.gi.size else math.nan
    if key == "forgetting":
        f = r.values["forgetting"]
        return s.get(key, f[~np.isnan(f)][-1] if (~np.isnan(f)).any() else math.nan)
    if key == "num_contexts":
        return s.get(key, r.extras["K"])
    if key == "ari":
        return s.get(key, r.extras["ari"])
    return s.get(key, math.nan)


def _where(root: Path | None, p: Path) -> str:
    """A run's directory relative to ``root`` (the runs' common parent)."""
    if root is None:
        return str(p)
    rel = Path(p).resolve().relative_to(root)
    return str(rel) if str(rel) != "." else str(p)


def final_table(groups: dict[str, list[Run]]) -> str:
    """Markdown: per method the mean [95% CI] over its seeds, then one row per run (its
    directory relative to the runs' common parent)."""
    every = [r.path for rs in groups.values() for r in rs]
    root = _common_root(every) if len(every) > 1 else None
    cols = _COLS
    head = "| method | runs (finished) | " + " | ".join(c[1] for c in cols) + " |"
    lines = [
        "### Final metrics: mean [95% CI] over seeds",
        "",
        head,
        "|" + "---|" * (len(cols) + 2),
    ]
    for label, rs in groups.items():
        vals = [
            _cell([float(_final(r, k)) for r in rs if _final(r, k) is not None]) for k, _ in cols
        ]
        lines.append(
            f"| {label} | {len(rs)} ({sum(r.finished for r in rs)}) | " + " | ".join(vals) + " |"
        )
    lines += [
        "",
        "### Runs († no summary yet: up to its last flushed test)"
        + (f" under `{root}`" if root is not None else ""),
        "",
        "| method | seed | tests | " + " | ".join(c[1] for c in cols) + " | path |",
        "|" + "---|" * (len(cols) + 4),
    ]
    for label, rs in groups.items():
        for r in sorted(rs, key=lambda r: r.seed):
            mark = "" if r.finished else " †"
            lines.append(
                f"| {label} | {r.seed}{mark} | {r.extras['tests']} | "
                + " | ".join(_fmt(_final(r, k)) for k, _ in cols)
                + f" | {_where(root, r.path)} |"
            )
    return "\n".join(lines) + "\n"
