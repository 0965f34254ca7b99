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

matplotlib.use("Agg")  # before any submodule imports pyplot: files only, no display
from analysis.figures.curves import _curves_figure, fig7, fig9  # noqa: E402
from analysis.figures.forgetting import _forgetting_figure  # noqa: E402
from analysis.figures.profiles import aggregate_figures  # noqa: E402
from analysis.figures.task_space import fig8, fig10  # noqa: E402
from analysis.load import RunSet  # noqa: E402
from analysis.select import Context  # noqa: E402
from analysis.style import MUJOCO, NAVIGATION  # noqa: E402

__all__ = ["aggregate_figures", "fig7", "fig8", "fig9", "fig10", "write_figures"]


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
    lines = [
        "# Figure captions",
        "",
        "What each figure drawn by `python -m analysis figures` shows, as printed under it.",
        "",
    ]
    lines += [f"- **{name}**: {text}" for name, text in captions.items()]
    (out / "captions.md").write_text("\n".join(lines) + "\n")
    return paths + [out / "captions.md"]
