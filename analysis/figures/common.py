"""What every figure shares: the style (fonts, grid), saving without a date, the caption under
a figure, the "no runs" mark, the mean line with its +-1 std band, and the counts of runs,
seeds and tasks the captions quote."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

from analysis.select import Context
from analysis.style import ENV_LABELS

R_AVE = r"$\mathcal{R}_{ave}$"
PANEL = "abcdefgh"
NUMBER_WORDS = {
    1: "One",
    2: "Two",
    3: "Three",
    4: "Four",
    5: "Five",
    6: "Six",
    7: "Seven",
    8: "Eight",
}
NO_RUNS = "no runs"
BAND = "band: ±1 sample std (ddof 1) over runs, where a point has two or more"

plt.rcParams.update(
    {
        "font.size": 9,
        "axes.titlesize": 9,
        "legend.fontsize": 8,
        "figure.dpi": 100,
        "savefig.dpi": 150,
        "axes.grid": True,
        "grid.alpha": 0.3,
    }
)


def _save(fig, out: Path, name: str) -> list[Path]:
    paths = [out / f"{name}.pdf", out / f"{name}.png"]
    # no creation date: the same runs give the same files
    fig.savefig(paths[0], bbox_inches="tight", metadata={"CreationDate": None})
    fig.savefig(paths[1], bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    return paths


def _no_data(ax, text: str = NO_RUNS) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="0.4")


CAPTION_FONTSIZE = 7


def _wrapped(fig, text: str, fontsize: float = CAPTION_FONTSIZE) -> str:
    """``text`` broken into lines no wider than ``fig``, as matplotlib's ``wrap=True`` breaks
    them in the PNG (measured at ``savefig.dpi``, where Agg's hinted text is widest), found
    once by bisection on each line's word count; the PDF gets the same lines. ``wrap=True``
    instead measures at every draw (four per figure: a tight bounding box and a draw, for PDF
    and PNG), trying each line's candidates from the longest down, about 3 ms a measurement of
    a long caption: a fifth of a figure build's time (docs/speed.md, "Figures")."""
    dpi = fig.dpi
    fig.set_dpi(plt.rcParams["savefig.dpi"])
    renderer = fig.canvas.get_renderer()
    width = fig.bbox.width
    probe = fig.text(0.0, 0.0, "", fontsize=fontsize)

    def fits(line: str) -> bool:
        probe.set_text(line)
        return probe.get_window_extent(renderer).width <= width

    lines = []
    for paragraph in text.split("\n"):
        words = paragraph.split(" ")
        while words:
            lo, hi = 1, len(words)  # the most words that fit; one word always goes on a line
            while lo < hi:
                mid = (lo + hi + 1) // 2
                lo, hi = (mid, hi) if fits(" ".join(words[:mid])) else (lo, mid - 1)
            lines.append(" ".join(words[:lo]))
            words = words[lo:]
    probe.remove()
    fig.set_dpi(dpi)
    return "\n".join(lines)


def _caption(fig, captions: dict | None, name: str, text: str) -> None:
    """The caption under the figure, and in captions.md (unwrapped)."""
    fig.text(
        0.0,
        -0.01,
        _wrapped(fig, text),
        ha="left",
        va="top",
        fontsize=CAPTION_FONTSIZE,
        color="0.25",
    )
    if captions is not None:
        captions[name] = text


def _seeds(seeds) -> str:
    """0,1,2,3,4 -> "seeds 0-4"; 0,2 -> "seeds 0, 2"."""
    s = sorted({int(x) for x in seeds})
    if not s:
        return "no seeds"
    if len(s) > 2 and s == list(range(s[0], s[-1] + 1)):
        return f"seeds {s[0]}-{s[-1]}"
    return ("seed " if len(s) == 1 else "seeds ") + ", ".join(map(str, s))


def _tasks(ctx: Context, runs: pd.DataFrame, envs) -> str:
    """Which task sequence the runs trained on (tasks.seed) and how many of its tasks, once
    where every env agrees, else per env."""
    parts = []
    for e in envs:
        r = runs[runs["env"] == e] if not runs.empty else runs
        ts = sorted({int(x) for x in r["num_tasks"] if pd.notna(x)}) if len(r) else []
        d = ctx.defaults.get(e)
        full = int(d["tasks"]["num_tasks"]) if d is not None else None
        if not ts:
            continue
        txt = "/".join(map(str, ts)) + " tasks"
        if full is not None and ts != [full]:
            txt = f"the first {'/'.join(map(str, ts))} of {full} tasks"
        seqs = sorted({int(x) for x in r["tasks_seed"] if pd.notna(x)})
        if seqs:
            txt = f"tasks.seed {'/'.join(map(str, seqs))}, {txt}"
        parts.append((ENV_LABELS[e], txt))
    if not parts:
        return "no runs"
    if len({t for _, t in parts}) == 1:
        return parts[0][1]
    return "; ".join(f"{e}: {t}" for e, t in parts)


def _counts(runs: pd.DataFrame, key: str, labels: dict) -> str:
    """n runs and their seeds per curve: "DaCoRL n=5 (seeds 0-4), ..."."""
    if runs.empty:
        return "no runs"
    out = []
    for k, lab in labels.items():
        r = runs[runs[key] == k]
        if len(r):
            out.append(f"{lab} n={len(r)} ({_seeds(r['seed'])})")
    return ", ".join(out) or "no runs"


def _band(
    ax, df: pd.DataFrame, x: str, y: str, label: str, color: str, line: tuple[str, str] = ("-", "o")
) -> None:
    """Mean over runs (one value per run and x) with a +-1 sample std band where there are
    two runs or more; a marker every few points so coinciding lines stay distinguishable."""
    g = df.groupby(x)[y]
    m, s, n = g.mean(), g.std(ddof=1), g.count()
    ls, marker = line
    every = max(1, len(m) // 8)
    ax.plot(
        m.index,
        m.values,
        color=color,
        label=label,
        lw=1.3,
        ls=ls,
        marker=marker,
        ms=3.5,
        markevery=(every // 2, every) if len(m) > 1 else None,
    )
    ok = (n >= 2).to_numpy()
    if ok.any():
        ax.fill_between(
            m.index,
            (m - s).where(ok).values,
            (m + s).where(ok).values,
            color=color,
            alpha=0.15,
            lw=0,
        )
