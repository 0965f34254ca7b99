"""The drawings of the task space: the contexts detection forms on Type I's goals at one to
seven contexts (Fig. 8), and the three navigation environments (Fig. 10)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.patches import Circle, Rectangle

from analysis.detection import DetectionStudy, choose_alpha
from analysis.figures.common import NUMBER_WORDS, PANEL, _no_data, _save
from analysis.select import Context
from analysis.style import FIG8_K, NAVIGATION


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
            ax.scatter(
                det.params[sel, 0],
                det.params[sel, 1],
                s=16,
                color=cmap(z % 10),
                marker="os^Dv<>p"[z % 8],
                alpha=0.85,
                lw=0,
            )
            ax.scatter(
                *det.centroid_params[z, :2],
                s=180,
                marker="*",
                color=cmap(z % 10),
                edgecolors="black",
                linewidths=0.8,
                zorder=3,
            )
        ax.text(
            0.02,
            0.02,
            f"$\\alpha={alpha:.2g}$, seed {seed}",
            transform=ax.transAxes,
            fontsize=7,
            color="0.3",
        )
    fig.tight_layout()
    return _save(fig, out, "fig8")


def fig10(ctx: Context, out: Path) -> list[Path]:
    from dacorl.build import build_setup
    from dacorl.envs.navigation import PUDDLE_RADII, split_params

    titles = {
        1: "Type I: the goal changes",
        2: "Type II: the puddles change",
        3: "Type III: both the goal and the puddles change",
    }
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
                ax.add_patch(
                    Circle(tuple(c), r, facecolor="white", edgecolor="0.55", lw=0.8, zorder=1)
                )
        ax.plot(*fam.start, "o", color="#2ca02c", ms=9, zorder=2)
        ax.annotate(
            r"$\dot{S}$",
            fam.start,
            xytext=(6, 6),
            textcoords="offset points",
            color="#2ca02c",
            fontsize=12,
        )
        ax.plot(*goals[0], "*", color="#ffbf00", ms=14, zorder=2)
        ax.annotate(
            r"$\dot{G}$",
            goals[0],
            xytext=(6, -14),
            textcoords="offset points",
            color="#ffbf00",
            fontsize=12,
        )
        ax.set_xticks([-0.5, 0, 0.5])
        ax.set_yticks([-0.5, 0, 0.5])
    fig.tight_layout()
    return _save(fig, out, "fig10")
