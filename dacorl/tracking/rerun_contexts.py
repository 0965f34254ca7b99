"""The context panels of ``run.rrd``, at each period start: the context map (tasks as 2-D points
coloured by context), its legend, the posterior as labelled bars, K_t and the ARI so far.
:class:`Contexts` is importable from :mod:`dacorl.tracking.rerun_draw` as well."""

from __future__ import annotations

import numpy as np
import rerun as rr

from dacorl.metrics import adjusted_rand_index
from dacorl.tracking.rerun_style import BAR_STROKE, NEW_COLOUR, bars, context_colour, up


def pca2(x: np.ndarray, extra: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
    """Project rows of ``x`` (and ``extra``, in the same space) on the first two principal
    components of ``x``. Signs are fixed so the picture does not flip from period to period."""
    d = x.shape[1]
    if d <= 2:
        pad = lambda a: np.pad(a, ((0, 0), (0, 2 - d)))  # noqa: E731
        return pad(x), None if extra is None else pad(extra)
    mu = x.mean(axis=0)
    # full_matrices: two components exist even for one or two tasks
    _, _, vt = np.linalg.svd(x - mu, full_matrices=True)
    w = vt[:2].T
    w *= np.sign(w[np.abs(w).argmax(axis=0), [0, 1]])
    return (x - mu) @ w, None if extra is None else (extra - mu) @ w


class Contexts:
    """At each period start: K_t, the ARI so far, the posterior as labelled bars, the context
    map (tasks as 2-D points coloured by context) and a legend of the contexts."""

    def __init__(self, rec: rr.RecordingStream, map_space: str):
        self.rec, self.map_space = rec, map_space
        self._tasks: list[tuple[np.ndarray, int]] = []  # per period: map position, context
        self.assigned: list[int] = []
        self.truth: list[int] = []

    def period(self, r: dict, p: int, z: int) -> None:
        log = self.rec.log
        k = int(r.get("num_contexts", z + 1))
        log("context/K", rr.Scalars(k))
        self.assigned.append(z)
        if r.get("true_context") is not None:
            self.truth.append(int(r["true_context"]))
            if len(self.truth) == len(self.assigned):
                log("context/ari", rr.Scalars(adjusted_rand_index(self.truth, self.assigned)))
        if r.get("posterior"):
            # records before posterior_new: every posterior offered a new context
            self._posterior(
                np.asarray(r["posterior"], dtype=float), z, r.get("posterior_new", True)
            )
        self._legend()
        self._map(r, p, z)

    def _posterior(self, post: np.ndarray, z: int, offers_new: bool = True) -> None:
        """Bars c0..c{n-2} and "new" (the option of a new context: CRP, LLIRL), or c0..c{n-1}
        (a one-hot over the existing contexts: Oracle, CDKD), the chosen one marked; a scale
        line at 0 and at 1."""
        n = len(post)
        k = n - 1 if offers_new else n  # the existing contexts
        names = [f"c{i}" for i in range(k)] + ["new"] * (n - k)
        # a value only where there is one to read: seven bars share a small view
        labels = [
            f"{c}: {v:.2f}" if v >= 0.005 or i == z else c
            for i, (c, v) in enumerate(zip(names, post, strict=True))
        ]
        if 0 <= z < n:  # a new context is numbered K_before: the last bar
            labels[z] += " (chosen)"
        colours = [context_colour(i) for i in range(k)] + [NEW_COLOUR] * (n - k)
        strips, cols = bars(post)
        self.rec.log(
            "context/posterior/bars",
            rr.LineStrips2D(strips, radii=BAR_STROKE, colors=[colours[i] for i in cols]),
        )
        self.rec.log(
            "context/posterior/labels",
            rr.Points2D(
                up([[i, min(1.0, v) + 0.1] for i, v in enumerate(post)]),
                radii=0.0,
                labels=labels,
                colors=colours,
            ),
        )
        self.rec.log(
            "context/posterior/scale",
            rr.LineStrips2D(
                [[[-0.6, 0], [n - 0.4, 0]], [[-0.6, -1], [n - 0.4, -1]]],
                radii=0.005,
                colors=[150, 150, 150],
            ),
        )

    def _legend(self) -> None:
        ks = sorted(set(self.assigned))
        labels = []
        for c in ks:
            mine = [t for t, a in zip(self.truth, self.assigned, strict=False) if a == c]
            n = self.assigned.count(c)
            vals, counts = np.unique(mine, return_counts=True) if mine else ([], [])
            truth = ", ".join(
                f"{v}x{m}" if len(vals) > 1 else f"{v}"
                for v, m in sorted(zip(vals, counts, strict=True), key=lambda t: -t[1])
            )
            labels.append(f"c{c}: {n} task{'s' * (n != 1)}" + (f", true {truth}" if mine else ""))
        # labels only: each is drawn on its context's colour
        pos = np.array([[0.0, float(i)] for i in range(len(ks))])
        self.rec.log("context/legend", rr.Points2D(pos, class_ids=ks, radii=0.0, labels=labels))

    def _map(self, r: dict, p: int, z: int) -> None:
        feature, params = r.get("feature"), r.get("task_params")
        use_params = self.map_space == "task_params" or feature is None
        point = params if use_params else feature
        if point is None:
            return
        self._tasks.append((np.asarray(point, dtype=float).ravel(), z))
        if len({len(x) for x, _ in self._tasks}) > 1:  # the space changed: start over
            self._tasks = self._tasks[-1:]
        x = np.stack([t for t, _ in self._tasks])
        ctx = np.array([c for _, c in self._tasks])
        cents, cents_ids = None, None
        if use_params:  # centroids in goal space: the mean goal of each context's tasks
            cents_ids = np.array(sorted(set(ctx.tolist())))
            cents = np.stack([x[ctx == k].mean(axis=0) for k in cents_ids])
        elif r.get("centroids"):
            cents = np.asarray(r["centroids"], dtype=float)
            cents_ids = np.arange(len(cents))
            if cents.ndim != 2 or cents.shape[1] != x.shape[1]:
                cents = None
        if use_params and x.shape[1] == 2:
            pos, cpos = x, cents
        else:
            pos, cpos = pca2(x, cents)
        span = float(np.ptp(pos, axis=0).max()) if len(pos) > 1 else 1.0
        rad = 0.012 * (span or 1.0)
        first = len(self.truth) - len(ctx)
        truth = [
            self.truth[first + i] if 0 <= first + i < len(self.truth) else None
            for i in range(len(ctx))
        ]
        self.rec.log(
            "context/map/tasks",
            rr.Points2D(
                up(pos),
                class_ids=ctx,
                radii=rad,
                show_labels=False,
                labels=[
                    f"T{i}: c{c}" + ("" if t is None else f" (true {t})")
                    for i, (c, t) in enumerate(zip(ctx, truth, strict=True))
                ],
            ),
        )
        self.rec.log(
            "context/map/current",
            rr.Points2D(up(pos[-1:]), class_ids=ctx[-1:], radii=2.5 * rad, labels=[f"period {p}"]),
        )
        if cpos is not None:
            self.rec.log(
                "context/map/centroids",
                rr.Points2D(
                    up(cpos),
                    class_ids=cents_ids,
                    radii=1.6 * rad,
                    labels=[f"c{k}" for k in cents_ids],
                ),
            )
