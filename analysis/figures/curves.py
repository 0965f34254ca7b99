"""The line figures: R_ave over training per method (Figs. 3 and 5), the training return of
each head init (Fig. 7) and R_ave per K_T (Fig. 9)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt

from analysis.detection import choose_alpha
from analysis.figures.common import (
    BAND,
    PANEL,
    R_AVE,
    _band,
    _caption,
    _counts,
    _no_data,
    _save,
    _seeds,
    _tasks,
)
from analysis.load import RunSet
from analysis.select import Context
from analysis.style import (
    ENV_LABELS,
    HEAD_INIT_COLORS,
    HEAD_INIT_LABELS,
    HEAD_INIT_LINES,
    HEAD_INITS,
    K_VALUES,
    METHOD_COLORS,
    METHOD_LABELS,
    METHOD_LINES,
    METHODS,
    NAVIGATION,
)


def _curves_figure(
    ctx: Context, rs: RunSet, envs, name: str, out: Path, captions: dict | None = None
) -> list[Path]:
    runs, protocol = ctx.main_runs(envs)
    curves = rs.curves()
    curves = curves[curves["path"].isin(runs["path"])] if not runs.empty else curves.iloc[:0]
    fig, axes = plt.subplots(1, len(envs), figsize=(4.0 * len(envs), 3.2), squeeze=False)
    handles, per_env = {}, []
    for i, (ax, env) in enumerate(zip(axes[0], envs, strict=True)):
        title = f"({PANEL[i]}) {ENV_LABELS[env]}"
        d = runs[(runs["env"] == env) & (runs["method"] == "dacorl")] if not runs.empty else runs
        if len(d) and d["num_contexts"].notna().any():
            k = d["num_contexts"].dropna()
            title += (
                f", DaCoRL's $K_T={k.iloc[0]:g}$"
                if len(k) == 1
                else f", DaCoRL's median $K_T={k.median():g}$ (range {k.min():g}-{k.max():g})"
            )
        ax.set_title(title)
        for m in METHODS:
            c = curves[(curves["env"] == env) & (curves["method"] == m)]
            if c.empty:
                ctx.need_main(env, m, protocol)
                continue
            _band(
                ax,
                c,
                "global_iteration",
                "R_ave",
                METHOD_LABELS[m],
                METHOD_COLORS[m],
                METHOD_LINES[m],
            )
            handles[m] = ax.get_lines()[-1]
        if not ax.get_lines():
            _no_data(ax)
        ax.set_xlabel("Policy iterations")
        ax.set_ylabel(R_AVE)
        r = runs[runs["env"] == env] if not runs.empty else runs
        per_env.append(f"{ENV_LABELS[env]}: {_counts(r, 'method', METHOD_LABELS)}")
    if handles:
        fig.legend(
            [handles[m] for m in METHODS if m in handles],
            [METHOD_LABELS[m] for m in METHODS if m in handles],
            loc="lower center",
            ncol=len(handles),
            bbox_to_anchor=(0.5, 1.0),
            frameon=False,
        )
    fig.tight_layout()
    _caption(
        fig,
        captions,
        name,
        f"R_ave over training; protocol {protocol}; "
        f"{_tasks(ctx, runs, envs)}; line: mean over runs, {BAND}. Runs per curve: "
        + "; ".join(per_env)
        + ".",
    )
    return _save(fig, out, name)


def fig7(ctx: Context, rs: RunSet, out: Path, captions: dict | None = None) -> list[Path]:
    runs, protocol = ctx.head_init_runs(NAVIGATION)
    tr = rs.train()
    tr = tr[tr["path"].isin(runs["path"])] if not runs.empty else tr.iloc[:0]
    tr = tr[tr["iteration"] <= 100]  # the first 100 policy iterations of each task
    fig, axes = plt.subplots(1, 3, figsize=(12.0, 3.2))
    per_env = []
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
            _band(
                ax,
                per_run,
                "iteration",
                "train_return",
                f"{HEAD_INIT_LABELS[h]} (n={n})",
                HEAD_INIT_COLORS[h],
                HEAD_INIT_LINES[h],
            )
        if not ax.get_lines():
            _no_data(ax)
        else:
            ax.legend(frameon=False)
        ax.set_xlabel("Policy iterations (within each task)")
        ax.set_ylabel("Average training return")
        r = runs[runs["env"] == env] if not runs.empty else runs
        per_env.append(f"{ENV_LABELS[env]}: {_counts(r, 'head_init', HEAD_INIT_LABELS)}")
    fig.tight_layout()
    _caption(
        fig,
        captions,
        "fig7",
        f"DaCoRL's training return over the first 100 iterations of each task, per head "
        f"init; protocol {protocol}; {_tasks(ctx, runs, NAVIGATION)}; line: mean over "
        f"runs, {BAND}. Runs: " + "; ".join(per_env) + ".",
    )
    return _save(fig, out, "fig7")


def fig9(ctx: Context, rs: RunSet, out: Path, captions: dict | None = None) -> list[Path]:
    from analysis.tables_contexts import BEYOND, _k_row

    runs, protocol = ctx.contexts_runs(NAVIGATION)
    curves = rs.curves()
    curves = curves[curves["path"].isin(runs["path"])] if not runs.empty else curves.iloc[:0]
    if not runs.empty:
        runs = runs.assign(K=[_k_row(k) for k in runs["num_contexts"]])
        curves = curves.merge(runs[["path", "K"]], on="path")
    cmap = plt.get_cmap("tab10")  # distinct colours even for adjacent K_T
    lines = ("-", "--", "-.", ":")
    marks = "os^Dv<>pX"
    fig, axes = plt.subplots(1, 3, figsize=(12.0, 3.2))
    per_env = []
    for i, (ax, env) in enumerate(zip(axes, NAVIGATION, strict=True)):
        ax.set_title(f"({PANEL[i]}) {ENV_LABELS[env]}")
        counts = []
        for j, k in enumerate((*K_VALUES, BEYOND)):
            c = curves[(curves["env"] == env) & (curves["K"] == k)] if not curves.empty else curves
            if c.empty:
                alpha = choose_alpha(ctx.intervals.get(env, {}), k) if k != BEYOND else None
                if alpha is not None:
                    ctx.need_alpha(env, alpha, protocol)
                continue
            n = c["path"].nunique()
            _band(
                ax,
                c,
                "global_iteration",
                "R_ave",
                f"$K_T={k}$ (n={n})".replace("≥", r"\geq "),
                cmap(j),
                (lines[j % len(lines)], marks[j % len(marks)]),
            )
            counts.append(f"K_T {k}: n={n}")
        if not ax.get_lines():
            _no_data(ax)
        else:
            ax.legend(frameon=False, ncol=2)
        ax.set_xlabel("Policy iterations")
        ax.set_ylabel(R_AVE)
        r = runs[runs["env"] == env] if not runs.empty else runs
        per_env.append(
            f"{ENV_LABELS[env]}: "
            + (", ".join(counts) or "no runs")
            + (f" ({_seeds(r['seed'])})" if len(r) else "")
        )
    fig.tight_layout()
    _caption(
        fig,
        captions,
        "fig9",
        f"R_ave of DaCoRL per K_T it ended with (any alpha; one run per "
        f"seed and context assignment); protocol {protocol}; "
        f"{_tasks(ctx, runs, NAVIGATION)}; line: mean over runs, {BAND}. Runs: "
        + "; ".join(per_env)
        + ".",
    )
    return _save(fig, out, "fig9")
