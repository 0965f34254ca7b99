"""What the run and comparison recordings share: colours, the context annotation, plot helpers.

Spatial views in rerun draw y downwards (image convention); the plots drawn in them here (bars,
maps, paths) are logged with y negated so that up means more, as in a chart. Images
(heatmaps) keep the matrix convention: row 0 (task 0) on top.
"""

from __future__ import annotations

import colorsys
from collections.abc import Sequence

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

#: matplotlib's tab10, then tab20's light shades: well apart for the first contexts
_BASE = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
    (174, 199, 232),
    (255, 187, 120),
    (152, 223, 138),
    (255, 152, 150),
    (197, 176, 213),
    (196, 156, 148),
    (247, 182, 210),
    (199, 199, 199),
    (219, 219, 141),
    (158, 218, 229),
]
NEW_COLOUR = (160, 160, 160)  # the posterior's "new context" option
ANNOTATED = 64  # class ids named in the annotation context up front (more when K grows)


def context_colour(k: int) -> tuple[int, int, int]:
    """The colour of context (head) ``k`` everywhere: map, posterior, legend, heads heatmap."""
    if k < len(_BASE):
        return _BASE[k]
    h = (k * 0.618034) % 1.0  # golden-ratio hues past the table
    r, g, b = colorsys.hsv_to_rgb(h, 0.65, 0.85)
    return int(255 * r), int(255 * g), int(255 * b)


def context_annotation(n: int = ANNOTATED) -> rr.AnnotationContext:
    """Class id k -> label ``c{k}`` and its colour, for every entity under the root."""
    return rr.AnnotationContext(
        [
            rr.ClassDescription(
                info=rr.AnnotationInfo(id=k, label=f"c{k}", color=context_colour(k))
            )
            for k in range(n)
        ]
    )


def whole_run() -> dict:
    """TimeSeriesView keywords: the x axis spans the whole run, not a window at the cursor."""
    rng = rr.TimeRange(start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite())
    return {"axis_x": rrb.TimeAxis(view_range=rng)}


def series(
    name: str,
    origin: str,
    contents: Sequence[str] | str | None = None,
    legend: bool = True,
    y_range: tuple[float, float] | None = None,
) -> rrb.TimeSeriesView:
    """A time series view over the whole run, its legend in the bottom right corner."""
    kw = whole_run()
    if y_range is not None:
        kw["axis_y"] = rrb.ScalarAxis(range=y_range)
    return rrb.TimeSeriesView(
        name=name,
        origin=origin,
        contents=contents if contents is not None else "$origin/**",
        plot_legend=rrb.PlotLegend("RightBottom", visible=legend),
        **kw,
    )


BAR_WIDTH = 0.8  # bars stand one unit apart
BAR_STROKE = 0.035  # radius of the strokes that fill a bar (they overlap: no gaps)
_FILL = np.linspace(-BAR_WIDTH / 2 + BAR_STROKE, BAR_WIDTH / 2 - BAR_STROKE, 16)


def bars(values: Sequence[float]) -> tuple[list[np.ndarray], list[int]]:
    """Filled bars (one per value, at x = 0, 1, ...) from 0 to the value, upwards for positive
    values (y negated: see the module docstring), as vertical strokes to draw with
    ``radii=BAR_STROKE``; and the bar of each stroke. (Spatial views have no filled box.)"""
    strips, owner = [], []
    for i, v in enumerate(values):
        for dx in _FILL:
            strips.append(np.array([[i + dx, 0.0], [i + dx, -float(v)]], dtype=np.float32))
            owner.append(i)
    return strips, owner


def up(xy: np.ndarray) -> np.ndarray:
    """2-D positions for a spatial view with y up (see the module docstring)."""
    a = np.asarray(xy, dtype=np.float32).reshape(-1, 2).copy()
    a[:, 1] *= -1
    return a
