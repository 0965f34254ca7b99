"""Figures 3-10 of the paper as PDF and PNG (matplotlib, Agg).

Curves: the mean across seeds as a line, +-1 std as a band, one colour and order per method in
every figure. Panels without runs say so; the commands that fill them are listed at the end.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.patches import Circle, Rectangle  # noqa: E402

from analysis.detection import DetectionStudy, choose_alpha  # noqa: E402
from analysis.load import RunSet  # noqa: E402
from analysis.select import Context  # noqa: E402
from analysis.style import (  # noqa: E402
    ENV_LABELS,
    FIG8_K,
    HEAD_INIT_COLORS,
    HEAD_INIT_LABELS,
    HEAD_INITS,
    K_VALUES,
    METHOD_COLORS,
    METHOD_LABELS,
    METHODS,
    MUJOCO,
    NAVIGATION,
)

R_AVE = r"$\mathcal{R}_{ave}$"
PANEL = "abcdefgh"
NUMBER_WORDS = {1: "One", 2: "Two", 3: "Three", 4: "Four", 5: "Five", 6: "Six", 7: "Seven",
                8: "Eight"}

plt.rcParams.update({"font.size": 9, "axes.titlesize": 9, "legend.fontsize": 8,
                     "figure.dpi": 100, "savefig.dpi": 150, "axes.grid": True,
                     "grid.alpha": 0.3})


def _save(fig, out: Path, name: str) -> list[Path]:
    paths = [out / f"{name}.pdf", out / f"{name}.png"]
    # no creation date: the same runs give the same files
    fig.savefig(paths[0], bbox_inches="tight", metadata={"CreationDate": None})
    fig.savefig(paths[1], bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    return paths


def _no_data(ax, text: str = "no runs yet") -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="0.4")


def _band(ax, df: pd.DataFrame, x: str, y: str, label: str, color: str) -> None:
    """Mean over runs (one value per run and x) with a +-1 std band."""
    g = df.groupby(x)[y]
    m, s = g.mean(), g.std(ddof=0).fillna(0.0)
    ax.plot(m.index, m.values, color=color, label=label, lw=1.3)
    ax.fill_between(m.index, (m - s).values, (m + s).values, color=color, alpha=0.2, lw=0)


def _curves_figure(ctx: Context, rs: RunSet, envs, name: str, out: Path) -> list[Path]:
    runs, protocol = ctx.main_runs(envs)
    curves = rs.curves()
    curves = curves[curves["path"].isin(runs["path"])] if not runs.empty else curves.iloc[:0]
    fig, axes = plt.subplots(1, len(envs), figsize=(4.0 * len(envs), 3.2), squeeze=False)
    handles = {}
    for i, (ax, env) in enumerate(zip(axes[0], envs, strict=True)):
        title = f"({PANEL[i]}) {ENV_LABELS[env]}"
        d = runs[(runs["env"] == env) & (runs["method"] == "dacorl")] if not runs.empty \
            else runs
        if len(d) and d["num_contexts"].notna().any():
            title += f", $K_T={d['num_contexts'].median():g}$"
        ax.set_title(title)
        for m in METHODS:
            c = curves[(curves["env"] == env) & (curves["method"] == m)]
            if c.empty:
                ctx.need_main(env, m, protocol)
                continue
            _band(ax, c, "global_iteration", "R_ave", METHOD_LABELS[m], METHOD_COLORS[m])
            handles[m] = ax.get_lines()[-1]
        if not ax.get_lines():
            _no_data(ax)
        ax.set_xlabel("Policy iterations")
        ax.set_ylabel(R_AVE)
    if handles:
        fig.legend([handles[m] for m in METHODS if m in handles],
                   [METHOD_LABELS[m] for m in METHODS if m in handles],
                   loc="lower center", ncol=len(handles), bbox_to_anchor=(0.5, 1.0),
                   frameon=False)
    fig.text(1.0, 0.0, f"protocol={protocol}", ha="right", va="bottom", fontsize=7,
             color="0.5")
    fig.tight_layout()
    return _save(fig, out, name)


def _forgetting_figure(ctx: Context, envs, name: str, out: Path) -> list[Path]:
    runs, protocol = ctx.main_runs(envs)
    methods = ("llirl", "dacorl")
    fig, ax = plt.subplots(figsize=(4.8, 3.0))
    x = np.arange(len(envs))
    width = 0.36
    any_bar = False
    for j, m in enumerate(methods):
        means, stds = [], []
        for env in envs:
            sub = runs[(runs["env"] == env) & (runs["method"] == m)] if not runs.empty else runs
            vals = sub["forgetting"].dropna() if len(sub) else pd.Series(dtype=float)
            if vals.empty:
                ctx.need_main(env, m, protocol)
            means.append(vals.mean() if len(vals) else np.nan)
            stds.append(vals.std(ddof=0) if len(vals) else np.nan)
        any_bar |= not np.all(np.isnan(means))
        ax.bar(x + (j - 0.5) * width, np.nan_to_num(means), width, yerr=np.nan_to_num(stds),
               color=METHOD_COLORS[m], label=METHOD_LABELS[m], capsize=3, alpha=0.85)
    if not any_bar:
        _no_data(ax)
    ax.axhline(0, color="0.3", lw=0.8)
    ax.set_xticks(x, [ENV_LABELS[e] for e in envs])
    ax.set_ylabel("Average forgetting $F$")
    ax.legend(frameon=False)
    ax.set_title(f"protocol={protocol}", fontsize=7, color="0.5", loc="right")
    fig.tight_layout()
    return _save(fig, out, name)


def fig7(ctx: Context, rs: RunSet, out: Path) -> list[Path]:
    runs, protocol = ctx.head_init_runs(NAVIGATION)
    tr = rs.train()
    tr = tr[tr["path"].isin(runs["path"])] if not runs.empty else tr.iloc[:0]
    tr = tr[tr["iteration"] <= 100]  # the first 100 policy iterations of each task
    fig, axes = plt.subplots(1, 3, figsize=(12.0, 3.2))
    for i, (ax, env) in enumerate(zip(axes, NAVIGATION, strict=True)):
        ax.set_title(f"({PANEL[i]}) {ENV_LABELS[env]}")
        for h in HEAD_INITS:
            t = tr[(tr["env"] == env) & (tr["head_init"] == h)]
            if t.empty:
                ctx.need_head_init(env, h, protocol)
                continue
            # per run: the average over all tasks at each within-task iteration
            per_run = t.groupby(["path", "iteration"], as_index=False)["train_return"].mean()
            n = per_run["path"].nunique()  # seeds differ by head init when time was short
            _band(ax, per_run, "iteration", "train_return", f"{HEAD_INIT_LABELS[h]} (n={n})",
                  HEAD_INIT_COLORS[h])
        if not ax.get_lines():
            _no_data(ax)
        else:
            ax.legend(frameon=False)
        ax.set_xlabel("Policy iterations (within each task)")
        ax.set_ylabel("Average training return")
    fig.text(1.0, 0.0, f"protocol={protocol}", ha="right", va="bottom", fontsize=7,
             color="0.5")
    fig.tight_layout()
    return _save(fig, out, "fig7")


def fig8(ctx: Context, out: Path) -> list[Path]:
    env = "navigation_type1"
    fig, axes = plt.subplots(2, 4, figsize=(12.0, 6.2))
    axes = axes.ravel()
    axes[-1].axis("off")
    studies: dict[str, DetectionStudy] = {}
    by_seed = ctx.intervals.get(env, {})
    cmap = plt.get_cmap("tab10")
    for i, k in enumerate(FIG8_K):
        ax = axes[i]
        ax.set_title(f"({PANEL[i]}) {NUMBER_WORDS[k]} context{'s' if k > 1 else ''}")
        ax.set_xlim(-0.55, 0.55)
        ax.set_ylim(-0.55, 0.55)
        ax.set_aspect("equal")
        ax.set_xlabel("goal x")
        ax.set_ylabel("goal y")
        # seed 0 (the default run) when it reaches this K_T, else the first seed that does
        seed = next((s for s in sorted(by_seed, key=int) if str(k) in by_seed[s]), None)
        if env not in ctx.defaults or seed is None:
            _no_data(ax, f"no alpha in [0, 1] gives $K_T={k}$")
            continue
        alpha = choose_alpha({seed: by_seed[seed]}, k)
        if seed not in studies:
            studies[seed] = DetectionStudy(ctx.defaults[env], int(seed))
        det = studies[seed].detect(alpha)
        for z in range(det.num_contexts):
            sel = det.assignments == z
            ax.scatter(det.params[sel, 0], det.params[sel, 1], s=16, color=cmap(z % 10),
                       marker="os^Dv<>p"[z % 8], alpha=0.85, lw=0)
            ax.scatter(*det.centroid_params[z, :2], s=180, marker="*", color=cmap(z % 10),
                       edgecolors="black", linewidths=0.8, zorder=3)
        ax.text(0.02, 0.02, f"$\\alpha={alpha:.2g}$, seed {seed}", transform=ax.transAxes,
                fontsize=7, color="0.3")
    fig.tight_layout()
    return _save(fig, out, "fig8")


def fig9(ctx: Context, rs: RunSet, out: Path) -> list[Path]:
    runs, protocol = ctx.contexts_runs(NAVIGATION)
    curves = rs.curves()
    curves = curves[curves["path"].isin(runs["path"])] if not runs.empty else curves.iloc[:0]
    if not runs.empty:
        curves = curves.merge(runs[["path", "num_contexts"]], on="path")
    cmap = plt.get_cmap("tab10")  # distinct colours even for adjacent K_T
    fig, axes = plt.subplots(1, 3, figsize=(12.0, 3.2))
    for i, (ax, env) in enumerate(zip(axes, NAVIGATION, strict=True)):
        ax.set_title(f"({PANEL[i]}) {ENV_LABELS[env]}")
        for k in K_VALUES:
            c = curves[(curves["env"] == env) & (curves["num_contexts"] == k)] \
                if not curves.empty else curves
            if c.empty:
                alpha = choose_alpha(ctx.intervals.get(env, {}), k)
                if alpha is not None:
                    ctx.need_alpha(env, alpha, protocol)
                continue
            _band(ax, c, "global_iteration", "R_ave", f"$K_T={k}$",
                  cmap(k - 1))
        if not ax.get_lines():
            _no_data(ax)
        else:
            ax.legend(frameon=False, ncol=2)
        ax.set_xlabel("Policy iterations")
        ax.set_ylabel(R_AVE)
    fig.text(1.0, 0.0, f"protocol={protocol}", ha="right", va="bottom", fontsize=7,
             color="0.5")
    fig.tight_layout()
    return _save(fig, out, "fig9")


def fig10(ctx: Context, out: Path) -> list[Path]:
    from dacorl.build import build_setup
    from dacorl.envs.navigation import PUDDLE_RADII, split_params

    titles = {1: "Type I: the goal changes", 2: "Type II: the puddles change",
              3: "Type III: both the goal and the puddles change"}
    fig, axes = plt.subplots(1, 3, figsize=(11.0, 3.9))
    for i, (ax, env) in enumerate(zip(axes, NAVIGATION, strict=True)):
        ax.set_title(f"({PANEL[i]}) {titles[i + 1]}")
        ax.set_xlim(-0.6, 0.6)
        ax.set_ylim(-0.6, 0.6)
        ax.set_aspect("equal")
        ax.grid(False)
        if env not in ctx.defaults:
            _no_data(ax, f"conf/env/{env}.yaml missing")
            continue
        d = ctx.defaults[env]
        setup = build_setup({"env": d["env"], "tasks": {**d["tasks"], "num_unseen": 0}})
        fam, seq = setup.family, setup.tasks
        # the dark square is the task space; puddles white as in the paper's drawing
        ax.add_patch(Rectangle((-0.5, -0.5), 1.0, 1.0, color="#30343f", zorder=0))
        goals, centres = split_params(fam.nav_type, seq.params[:1])
        if centres is not None:
            for c, r in zip(centres[0], PUDDLE_RADII, strict=True):
                ax.add_patch(Circle(tuple(c), r, facecolor="white", edgecolor="0.55", lw=0.8,
                                    zorder=1))
        ax.plot(*fam.start, "o", color="#2ca02c", ms=9, zorder=2)
        ax.annotate(r"$\dot{S}$", fam.start, xytext=(6, 6), textcoords="offset points",
                    color="#2ca02c", fontsize=12)
        ax.plot(*goals[0], "*", color="#ffbf00", ms=14, zorder=2)
        ax.annotate(r"$\dot{G}$", goals[0], xytext=(6, -14), textcoords="offset points",
                    color="#ffbf00", fontsize=12)
        ax.set_xticks([-0.5, 0, 0.5])
        ax.set_yticks([-0.5, 0, 0.5])
    fig.tight_layout()
    return _save(fig, out, "fig10")


def write_figures(ctx: Context, rs: RunSet, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    paths += _curves_figure(ctx, rs, NAVIGATION, "fig3", out)
    paths += _forgetting_figure(ctx, NAVIGATION, "fig4", out)
    paths += _curves_figure(ctx, rs, MUJOCO, "fig5", out)
    paths += _forgetting_figure(ctx, MUJOCO, "fig6", out)
    paths += fig7(ctx, rs, out)
    paths += fig8(ctx, out)
    paths += fig9(ctx, rs, out)
    paths += fig10(ctx, out)
    return paths
