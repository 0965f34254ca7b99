"""Figures 3-10 of the paper as PDF and PNG (matplotlib, Agg), and two aggregate figures
(``performance_profile``, ``aggregate_intervals``: :mod:`analysis.aggregate`).

Curves: the mean across seeds as a line, +-1 sample std (ddof 1) as a band where a point has
two runs or more, one colour, line style and marker per method in every figure, so curves that
coincide (DaCoRL and its Oracle) stay visible. Every figure carries its caption below the plot
(also written to ``captions.md``): the protocol, n runs per curve, which seeds and how many tasks.
Panels and bars without runs say "no runs"; the commands that fill them are listed at the end.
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
    HEAD_INIT_LINES,
    HEAD_INITS,
    K_VALUES,
    METHOD_COLORS,
    METHOD_LABELS,
    METHOD_LINES,
    METHODS,
    MUJOCO,
    NAVIGATION,
)

R_AVE = r"$\mathcal{R}_{ave}$"
PANEL = "abcdefgh"
NUMBER_WORDS = {1: "One", 2: "Two", 3: "Three", 4: "Four", 5: "Five", 6: "Six", 7: "Seven",
                8: "Eight"}
NO_RUNS = "no runs"
BAND = "band: ±1 sample std (ddof 1) over runs, where a point has two or more"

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


def _no_data(ax, text: str = NO_RUNS) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="0.4")


def _caption(fig, captions: dict | None, name: str, text: str) -> None:
    """The caption under the figure, and in captions.md."""
    fig.text(0.0, -0.01, text, ha="left", va="top", fontsize=7, color="0.25", wrap=True)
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
    """How many tasks the runs trained on, per env where it is not the default."""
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


def _band(ax, df: pd.DataFrame, x: str, y: str, label: str, color: str,
          line: tuple[str, str] = ("-", "o")) -> None:
    """Mean over runs (one value per run and x) with a +-1 sample std band where there are
    two runs or more; a marker every few points so coinciding lines stay distinguishable."""
    g = df.groupby(x)[y]
    m, s, n = g.mean(), g.std(ddof=1), g.count()
    ls, marker = line
    every = max(1, len(m) // 8)
    ax.plot(m.index, m.values, color=color, label=label, lw=1.3, ls=ls, marker=marker, ms=3.5,
            markevery=(every // 2, every) if len(m) > 1 else None)
    ok = (n >= 2).to_numpy()
    if ok.any():
        ax.fill_between(m.index, (m - s).where(ok).values, (m + s).where(ok).values,
                        color=color, alpha=0.15, lw=0)


def _curves_figure(ctx: Context, rs: RunSet, envs, name: str, out: Path,
                   captions: dict | None = None) -> list[Path]:
    runs, protocol = ctx.main_runs(envs)
    curves = rs.curves()
    curves = curves[curves["path"].isin(runs["path"])] if not runs.empty else curves.iloc[:0]
    fig, axes = plt.subplots(1, len(envs), figsize=(4.0 * len(envs), 3.2), squeeze=False)
    handles, per_env = {}, []
    for i, (ax, env) in enumerate(zip(axes[0], envs, strict=True)):
        title = f"({PANEL[i]}) {ENV_LABELS[env]}"
        d = runs[(runs["env"] == env) & (runs["method"] == "dacorl")] if not runs.empty \
            else runs
        if len(d) and d["num_contexts"].notna().any():
            k = d["num_contexts"].dropna()
            title += (f", DaCoRL's $K_T={k.iloc[0]:g}$" if len(k) == 1 else
                      f", DaCoRL's median $K_T={k.median():g}$ "
                      f"(range {k.min():g}-{k.max():g})")
        ax.set_title(title)
        for m in METHODS:
            c = curves[(curves["env"] == env) & (curves["method"] == m)]
            if c.empty:
                ctx.need_main(env, m, protocol)
                continue
            _band(ax, c, "global_iteration", "R_ave", METHOD_LABELS[m], METHOD_COLORS[m],
                  METHOD_LINES[m])
            handles[m] = ax.get_lines()[-1]
        if not ax.get_lines():
            _no_data(ax)
        ax.set_xlabel("Policy iterations")
        ax.set_ylabel(R_AVE)
        r = runs[runs["env"] == env] if not runs.empty else runs
        per_env.append(f"{ENV_LABELS[env]}: {_counts(r, 'method', METHOD_LABELS)}")
    if handles:
        fig.legend([handles[m] for m in METHODS if m in handles],
                   [METHOD_LABELS[m] for m in METHODS if m in handles],
                   loc="lower center", ncol=len(handles), bbox_to_anchor=(0.5, 1.0),
                   frameon=False)
    fig.tight_layout()
    _caption(fig, captions, name,
             f"R_ave over training; protocol {protocol}; "
             f"{_tasks(ctx, runs, envs)}; line: mean over runs, {BAND}. Runs per curve: "
             + "; ".join(per_env) + ".")
    return _save(fig, out, name)


def _forgetting_figure(ctx: Context, envs, name: str, out: Path,
                       captions: dict | None = None) -> list[Path]:
    runs, protocol = ctx.main_runs(envs)
    methods = ("llirl", "dacorl")
    fig, ax = plt.subplots(figsize=(4.8, 3.0))
    x = np.arange(len(envs))
    width = 0.36
    drawn, notes = False, []
    for j, m in enumerate(methods):
        for i, env in enumerate(envs):
            sub = runs[(runs["env"] == env) & (runs["method"] == m)] if not runs.empty else runs
            vals = sub["forgetting"].dropna() if len(sub) else pd.Series(dtype=float)
            pos = x[i] + (j - 0.5) * width
            if vals.empty:  # no bar of height 0: say there is nothing
                ctx.need_main(env, m, protocol)
                ax.text(pos, 0, NO_RUNS, rotation=90, ha="center", va="bottom", fontsize=6,
                        color="0.4")
                continue
            n = len(vals)
            # an error bar only where there is a spread to show (two runs or more)
            ax.bar(pos, vals.mean(), width, yerr=vals.std(ddof=1) if n > 1 else None,
                   color=METHOD_COLORS[m], capsize=3, alpha=0.85,
                   hatch="//" if m == "llirl" else None, edgecolor="white")
            sd = vals.std(ddof=1) if n > 1 else 0.0
            tip = vals.mean() + sd if vals.mean() >= 0 else vals.mean() - sd
            ax.annotate(f"n={n}", (pos, tip), xytext=(0, 2 if vals.mean() >= 0 else -8),
                        textcoords="offset points", ha="center", fontsize=6)
            drawn = True
            notes.append(f"{METHOD_LABELS[m]} {ENV_LABELS[env]} n={n} ({_seeds(sub['seed'])})")
    if not drawn:
        _no_data(ax)
    ax.axhline(0, color="0.3", lw=0.8)
    ax.set_xticks(x, [ENV_LABELS[e] for e in envs])
    ax.set_xlim(-0.6, len(envs) - 0.4)
    ax.set_ylabel("Average forgetting $F$")
    # one legend entry per method, drawn or not (its bars may all read "no runs")
    from matplotlib.patches import Patch

    ax.legend([Patch(facecolor=METHOD_COLORS[m], alpha=0.85, hatch="//" if m == "llirl"
                     else None, edgecolor="white") for m in methods],
              [METHOD_LABELS[m] for m in methods], frameon=False)
    fig.tight_layout()
    _caption(fig, captions, name,
             f"Average forgetting F, LLIRL and DaCoRL; protocol {protocol}; "
             f"{_tasks(ctx, runs, envs)}; bar: mean over runs, error bar ±1 sample std (ddof 1) "
             "where there are two runs or more. Runs: " + ("; ".join(notes) or "none") + ".")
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
            _band(ax, per_run, "iteration", "train_return", f"{HEAD_INIT_LABELS[h]} (n={n})",
                  HEAD_INIT_COLORS[h], HEAD_INIT_LINES[h])
        if not ax.get_lines():
            _no_data(ax)
        else:
            ax.legend(frameon=False)
        ax.set_xlabel("Policy iterations (within each task)")
        ax.set_ylabel("Average training return")
        r = runs[runs["env"] == env] if not runs.empty else runs
        per_env.append(f"{ENV_LABELS[env]}: {_counts(r, 'head_init', HEAD_INIT_LABELS)}")
    fig.tight_layout()
    _caption(fig, captions, "fig7",
             f"DaCoRL's training return over the first 100 iterations of each task, per head "
             f"init; protocol {protocol}; {_tasks(ctx, runs, NAVIGATION)}; line: mean over "
             f"runs, {BAND}. Runs: " + "; ".join(per_env) + ".")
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
            c = curves[(curves["env"] == env) & (curves["K"] == k)] \
                if not curves.empty else curves
            if c.empty:
                alpha = choose_alpha(ctx.intervals.get(env, {}), k) if k != BEYOND else None
                if alpha is not None:
                    ctx.need_alpha(env, alpha, protocol)
                continue
            n = c["path"].nunique()
            _band(ax, c, "global_iteration", "R_ave", f"$K_T={k}$ (n={n})".replace("≥", r"\geq "),
                  cmap(j), (lines[j % len(lines)], marks[j % len(marks)]))
            counts.append(f"K_T {k}: n={n}")
        if not ax.get_lines():
            _no_data(ax)
        else:
            ax.legend(frameon=False, ncol=2)
        ax.set_xlabel("Policy iterations")
        ax.set_ylabel(R_AVE)
        r = runs[runs["env"] == env] if not runs.empty else runs
        per_env.append(f"{ENV_LABELS[env]}: " + (", ".join(counts) or "no runs")
                       + (f" ({_seeds(r['seed'])})" if len(r) else ""))
    fig.tight_layout()
    _caption(fig, captions, "fig9",
             f"R_ave of DaCoRL per K_T it ended with (any alpha; one run per "
             f"seed and context assignment); protocol {protocol}; "
             f"{_tasks(ctx, runs, NAVIGATION)}; line: mean over runs, {BAND}. Runs: "
             + "; ".join(per_env) + ".")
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


def aggregate_figures(ctx: Context, out: Path, captions: dict | None = None) -> list[Path]:
    """The performance profile and the aggregate intervals (IQM, mean, P(DaCoRL > X)) of
    :mod:`analysis.aggregate`, one row of panels per family of envs."""
    from analysis import aggregate as agg

    fams = agg.build(ctx)
    paths = []
    # -- performance profiles
    fig, axes = plt.subplots(1, len(fams), figsize=(4.6 * len(fams), 3.3), squeeze=False)
    notes = []
    for ax, fam in zip(axes[0], fams, strict=True):
        ax.set_title(f"{fam.title}, protocol {fam.protocol}")
        prof, cis = agg.profiles(fam)
        for m in METHODS:
            if m not in prof:
                continue
            ls, marker = METHOD_LINES[m]
            ax.plot(agg.TAUS, prof[m], color=METHOD_COLORS[m], ls=ls, marker=marker, ms=3,
                    markevery=(METHODS.index(m), 8), lw=1.3,
                    label=f"{METHOD_LABELS[m]} (n={fam.n_runs[m]})")
            ax.fill_between(agg.TAUS, cis[m][0], cis[m][1], color=METHOD_COLORS[m],
                            alpha=0.12, lw=0)
        if not prof:
            _no_data(ax)
        else:
            ax.legend(frameon=False, fontsize=7)
        ax.set_xlabel(r"normalised score $\tau$")
        ax.set_ylabel(r"fraction of runs with score $> \tau$")
        ax.set_ylim(-0.02, 1.02)
        notes.append(_fam_note(fam, agg))
    fig.tight_layout()
    _caption(fig, captions, "performance_profile",
             "Performance profiles (rliable score distributions): the fraction of (env x seed) "
             "runs whose normalised R̄_ave exceeds tau; 0 / 1 = the lowest / highest per-method "
             "mean of the methods not told the labels, per env; band: 95% stratified bootstrap. "
             + " ".join(notes))
    paths += _save(fig, out, "performance_profile")
    # -- aggregate intervals
    cols = (("IQM", 0), ("Mean", 1), ("P(DaCoRL > X)", None))
    fig, axes = plt.subplots(len(fams), 3, figsize=(11.0, 2.4 * len(fams)), squeeze=False)
    for row, fam in zip(axes, fams, strict=True):
        for ax, (title, idx) in zip(row, cols, strict=True):
            ax.set_title(f"{title}: {fam.title.split(' (')[0]}, protocol {fam.protocol}")
            shown = [m for m in METHODS if (m in fam.point if idx is not None else m in fam.poi)]
            for y, m in enumerate(shown):
                if idx is None:
                    p, lo, hi = fam.poi[m]
                else:
                    p, (lo, hi) = fam.point[m][idx], fam.interval[m][idx]
                ax.plot([lo, hi], [y, y], color=METHOD_COLORS[m], lw=5, alpha=0.6,
                        solid_capstyle="butt")
                ax.plot([p], [y], marker="|", color="black", ms=12, mew=1.5)
                if hi - lo < 1e-9:  # no spread (one run per env): the estimate alone
                    ax.plot([p], [y], marker=METHOD_LINES[m][1], color=METHOD_COLORS[m], ms=5)
            ax.set_yticks(range(len(shown)),
                          [f"{METHOD_LABELS[m]} (n={fam.n_runs[m]})" for m in shown])
            ax.invert_yaxis()
            if idx is None:
                ax.axvline(0.5, color="0.4", lw=0.8, ls="--")
                ax.set_xlim(-0.02, 1.02)
            if not shown:
                _no_data(ax, NO_RUNS if not fam.scores else "no DaCoRL runs")
                ax.set_yticks([])
    fig.tight_layout()
    _caption(fig, captions, "aggregate_intervals",
             "Aggregate normalised R̄_ave over (env x seed) runs: IQM and mean (bar: 95% "
             "stratified-bootstrap interval, tick: estimate; a marker alone where the runs "
             "give no spread) and the probability that a run of DaCoRL beats one of each other "
             "method (0.5: no difference). " + " ".join(notes))
    paths += _save(fig, out, "aggregate_intervals")
    return paths


def _fam_note(fam, agg) -> str:
    if not fam.scores:
        return f"{fam.title}: no runs to aggregate."
    n = ", ".join(f"{METHOD_LABELS[m]} n={fam.n_runs[m]} ({_seeds(fam.seeds[m])})"
                  for m in METHODS if m in fam.scores)
    left = ", ".join(f"{METHOD_LABELS[m]} ({fam.left_out[m]})" for m in METHODS
                     if m in fam.left_out)
    return (f"{fam.title} (protocol {fam.protocol}; envs "
            + ", ".join(ENV_LABELS[e] for e in fam.envs) + f"): {n}"
            + (f"; not aggregated: {left}" if left else "") + ".")


def write_figures(ctx: Context, rs: RunSet, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    captions: dict[str, str] = {}
    paths = []
    paths += _curves_figure(ctx, rs, NAVIGATION, "fig3", out, captions)
    paths += _forgetting_figure(ctx, NAVIGATION, "fig4", out, captions)
    paths += _curves_figure(ctx, rs, MUJOCO, "fig5", out, captions)
    paths += _forgetting_figure(ctx, MUJOCO, "fig6", out, captions)
    paths += fig7(ctx, rs, out, captions)
    paths += fig8(ctx, out)
    paths += fig9(ctx, rs, out, captions)
    paths += fig10(ctx, out)
    paths += aggregate_figures(ctx, out, captions)
    lines = ["# Figure captions", "", "What each figure drawn by `python -m analysis figures` "
             "shows, as printed under it.", ""]
    lines += [f"- **{name}**: {text}" for name, text in captions.items()]
    (out / "captions.md").write_text("\n".join(lines) + "\n")
    return paths + [out / "captions.md"]
