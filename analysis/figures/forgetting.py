"""The forgetting bars of LLIRL and DaCoRL (Figs. 4 and 6)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from analysis.figures.common import NO_RUNS, _caption, _no_data, _save, _seeds, _tasks
from analysis.select import Context
from analysis.style import ENV_LABELS, METHOD_COLORS, METHOD_LABELS

_METHODS = ("llirl", "dacorl")
_WIDTH = 0.36


def _forgetting_figure(
    ctx: Context, envs, name: str, out: Path, captions: dict | None = None
) -> list[Path]:
    runs, protocol = ctx.main_runs(envs)
    methods = _METHODS
    fig, ax = plt.subplots(figsize=(4.8, 3.0))
    x = np.arange(len(envs))
    drawn, notes = False, []
    for j, m in enumerate(methods):
        for i, env in enumerate(envs):
            note = _bar(ax, ctx, runs, protocol, env, m, x[i] + (j - 0.5) * _WIDTH)
            if note is not None:
                drawn = True
                notes.append(note)
    if not drawn:
        _no_data(ax)
    ax.axhline(0, color="0.3", lw=0.8)
    ax.set_xticks(x, [ENV_LABELS[e] for e in envs])
    ax.set_xlim(-0.6, len(envs) - 0.4)
    ax.set_ylabel("Average forgetting $F$")
    _legend(ax, methods)
    fig.tight_layout()
    _caption(
        fig,
        captions,
        name,
        f"Average forgetting F, LLIRL and DaCoRL; protocol {protocol}; "
        f"{_tasks(ctx, runs, envs)}; bar: mean over runs, error bar ±1 sample std (ddof 1) "
        "where there are two runs or more. Runs: " + ("; ".join(notes) or "none") + ".",
    )
    return _save(fig, out, name)


def _bar(ax, ctx: Context, runs: pd.DataFrame, protocol, env: str, m: str, pos) -> str | None:
    """The bar of method ``m`` on ``env`` at ``pos``, with its n; its caption note, or None
    (no runs: the bar says so, and the missing cell is recorded)."""
    sub = runs[(runs["env"] == env) & (runs["method"] == m)] if not runs.empty else runs
    vals = sub["forgetting"].dropna() if len(sub) else pd.Series(dtype=float)
    if vals.empty:  # no bar of height 0: say there is nothing
        ctx.need_main(env, m, protocol)
        ax.text(pos, 0, NO_RUNS, rotation=90, ha="center", va="bottom", fontsize=6, color="0.4")
        return None
    n = len(vals)
    # an error bar only where there is a spread to show (two runs or more)
    ax.bar(
        pos,
        vals.mean(),
        _WIDTH,
        yerr=vals.std(ddof=1) if n > 1 else None,
        color=METHOD_COLORS[m],
        capsize=3,
        alpha=0.85,
        hatch="//" if m == "llirl" else None,
        edgecolor="white",
    )
    sd = vals.std(ddof=1) if n > 1 else 0.0
    tip = vals.mean() + sd if vals.mean() >= 0 else vals.mean() - sd
    ax.annotate(
        f"n={n}",
        (pos, tip),
        xytext=(0, 2 if vals.mean() >= 0 else -8),
        textcoords="offset points",
        ha="center",
        fontsize=6,
    )
    return f"{METHOD_LABELS[m]} {ENV_LABELS[env]} n={n} ({_seeds(sub['seed'])})"


def _legend(ax, methods) -> None:
    """One legend entry per method, drawn or not (its bars may all read "no runs")."""
    from matplotlib.patches import Patch

    ax.legend(
        [
            Patch(
                facecolor=METHOD_COLORS[m],
                alpha=0.85,
                hatch="//" if m == "llirl" else None,
                edgecolor="white",
            )
            for m in methods
        ],
        [METHOD_LABELS[m] for m in methods],
        frameon=False,
    )
