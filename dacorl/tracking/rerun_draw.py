"""The pictures of ``run.rrd`` that keep state between records: the tasks x tests heatmaps and
transfer matrix, the context panels (map, legend, posterior, K_t, ARI), and the behaviour
view (navigation: the period's task and its test episodes' paths; MuJoCo: a test episode as
video, :mod:`dacorl.tracking.video`). The context panels are :mod:`dacorl.tracking.rerun_contexts`
(:class:`Contexts`, re-exported here)."""

from __future__ import annotations

from typing import Any

import numpy as np
import rerun as rr

from dacorl.tracking.rerun_contexts import Contexts, pca2
from dacorl.tracking.rerun_style import up

__all__ = ["HEAT_COLORMAP", "HEAT_EVERY", "Behaviour", "Contexts", "Heatmaps", "pca2"]

HEAT_COLORMAP = "viridis"
HEAT_EVERY = 10  # periods between two tasks x tests heatmaps (and at the last period)


class Heatmaps:
    """``test/heatmap/returns`` (test return) and ``test/heatmap/heads`` (head used, coloured by
    context): tasks (rows) x tests (columns), every ``HEAT_EVERY`` periods and at the last
    one; ``test/transfer/matrix``: the transfer matrix so far, tasks x finished periods
    (column j: the test at the end of period j), at each period's end. One colour scale for
    all: the range of the returns so far. Whole images, one entity each: a chunk per image
    block costs more in schema than its data."""

    def __init__(
        self, rec: rr.RecordingStream, tests_per_period: int | None, num_tasks: int | None
    ):
        self.rec, self.tpp, self.num_tasks = rec, tests_per_period, num_tasks
        # one period per unit of x: the tasks x tests heatmap is as wide as the transfer matrix
        self._scale = [1.0 / tests_per_period if tests_per_period else 1.0, 1.0, 1.0]
        self._cols: list[np.ndarray] = []
        self._keys: list[np.ndarray] = []
        self._transfer: list[np.ndarray] = []
        self._x0: int | None = None  # column of the first test seen (a resumed part: later)
        self._p0: int | None = None  # its period
        self._lo, self._hi = np.inf, -np.inf
        self._shown = 0  # tests in the heatmap logged last

    def test(self, r: dict, ipt: int) -> None:
        returns = np.asarray(r["returns"], dtype=np.float32)
        keys = np.asarray(r.get("policy_keys", np.zeros(len(returns))), dtype=np.uint16)
        if self._cols and len(returns) != len(self._cols[0]):  # the task count changed
            self._cols, self._keys, self._transfer, self._x0 = [], [], [], None
        p, it = int(r.get("period", 0)), int(r.get("iteration", 0))
        if self._x0 is None:
            self._x0 = p * self.tpp + it * self.tpp // ipt - 1 if self.tpp else 0
            self._p0 = p
        self._cols.append(returns)
        self._keys.append(keys)
        if np.isfinite(returns).any():
            self._lo = min(self._lo, float(np.nanmin(returns)))
            self._hi = max(self._hi, float(np.nanmax(returns)))
        if it != ipt:
            return
        self._transfer.append(returns)  # the period's last test
        self.rec.log(
            "test/transfer/matrix",
            rr.Transform3D(translation=[float(self._p0), 0, 0]),
            self._depth(np.stack(self._transfer, axis=1)),
        )
        if (p + 1) % HEAT_EVERY == 0 or (self.num_tasks and p + 1 >= self.num_tasks):
            self.heatmap()
        n = len(returns)
        if len(self._transfer) == 1:  # R_i(i): each task's own period
            self.rec.log(
                "test/transfer/diagonal",
                rr.LineStrips2D([[[0, 0], [n, n]]], radii=0.04, colors=[255, 255, 255]),
                static=True,
            )

    def _depth(self, a: np.ndarray) -> rr.DepthImage:
        pad = 0.02 * (self._hi - self._lo) or 1.0
        return rr.DepthImage(
            a.astype(np.float16),
            meter=1.0,
            colormap=HEAT_COLORMAP,
            depth_range=(self._lo - pad, self._hi + pad),
        )

    def heatmap(self) -> None:
        """Log the tasks x tests images of every test so far (if there is anything new)."""
        if not self._cols or len(self._cols) == self._shown:
            return
        self._shown = len(self._cols)
        at = rr.Transform3D(
            translation=[float(self._x0 or 0) * self._scale[0], 0, 0], scale=self._scale
        )
        self.rec.log("test/heatmap/returns", at, self._depth(np.stack(self._cols, axis=1)))
        keys = np.stack(self._keys, axis=1)
        if keys.max(initial=0) < 256:
            keys = keys.astype(np.uint8)
        self.rec.log("test/heatmap/heads", at, rr.SegmentationImage(keys, opacity=1.0))


class Behaviour:
    """``behaviour/``: the period's task (start, goal, puddles) from its parameters at the
    period start; its test episodes' paths (an ``/episodes`` record) at the period end, each
    coloured by the head that drove it.

    ``nav_type`` 0 (MuJoCo; any value but 1, 2, 3): no scene; ``/episodes`` records with
    ``qpos`` are rendered as video (``video``: the ``tracking.video`` settings) and
    :meth:`close` frees the renderer."""

    def __init__(
        self, rec: rr.RecordingStream, nav_type: int, root: str = "behaviour", video: Any = None
    ):
        from dacorl.envs.navigation import NavigationFamily

        self.rec, self.nav_type, self.root = rec, nav_type, root
        self.video = None
        if nav_type not in (1, 2, 3):
            from dacorl.tracking.video import EpisodeVideo, video_settings

            self.video = EpisodeVideo(rec, root, video_settings(video))
            return
        family = NavigationFamily(nav_type)
        self.start, self.param_dim = np.asarray(family.start, dtype=float), family.param_dim
        self.rec.log(
            f"{root}/area",
            rr.LineStrips2D(
                [up([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5]])],
                radii=0.003,
                colors=[150, 150, 150],
            ),
            static=True,
        )

    def period_start(self, params, p: int) -> None:
        from dacorl.envs.navigation import PUDDLE_RADII, split_params

        if self.video is not None or params is None or np.size(params) != self.param_dim:
            return
        goals, centres = split_params(self.nav_type, np.asarray(params, dtype=float))
        self.rec.log(f"{self.root}/paths", rr.Clear(recursive=True))  # the last period's
        self._scene(
            goals[0], None if centres is None else np.column_stack([centres[0], PUDDLE_RADII]), p
        )

    def _scene(self, goal, puddles, p: int) -> None:
        log = self.rec.log
        log(
            f"{self.root}/start",
            rr.Points2D(up(self.start), radii=0.015, colors=[90, 90, 90], labels=["start"]),
        )
        log(
            f"{self.root}/goal",
            rr.Points2D(up(goal), radii=0.025, colors=[230, 50, 50], labels=[f"goal (task {p})"]),
        )
        if puddles is not None and len(puddles):
            pu = np.asarray(puddles, dtype=float).reshape(-1, 3)
            log(
                f"{self.root}/puddles",
                rr.Points2D(
                    up(pu[:, :2]),
                    radii=pu[:, 2],
                    colors=[150, 190, 235],
                    labels=["puddle"] * len(pu),
                    show_labels=False,
                ),
            )
        else:
            log(f"{self.root}/puddles", rr.Clear(recursive=False))

    def episodes(self, r: dict, time_ns: int | None = None) -> None:
        """``paths`` (one list of [x, y] per episode), ``policy_keys`` or ``policy_key``,
        ``returns``; optional ``goal``, ``puddles`` ([x, y, radius] each) override the scene.
        A MuJoCo record (``qpos``, ``env``): its video."""
        if self.video is not None:
            self.video.log(r, time_ns)
            return
        paths = [np.asarray(q, dtype=float).reshape(-1, 2) for q in r.get("paths") or []]
        if not paths:
            return
        if r.get("goal") is not None:
            self._scene(r["goal"], r.get("puddles"), int(r.get("period", 0)))
        keys = r.get("policy_keys")
        if keys is None:
            keys = [int(r.get("policy_key", 0))] * len(paths)
        rets = list(r.get("returns") or [])
        labels = [
            f"head c{int(k)}" + (f": return {rets[i]:.1f}" if i < len(rets) else "")
            for i, k in enumerate(keys)
        ]
        self.rec.log(
            f"{self.root}/paths",
            rr.LineStrips2D(
                [up(q) for q in paths],
                radii=0.004,
                class_ids=[int(k) for k in keys],
                labels=labels,
                show_labels=False,
            ),
        )
        self.rec.log(
            f"{self.root}/paths/ends",
            rr.Points2D(
                up(np.stack([q[-1] for q in paths])),
                radii=0.008,
                class_ids=[int(k) for k in keys],
                show_labels=False,
            ),
        )

    def close(self) -> None:
        if self.video is not None:
            self.video.close()
