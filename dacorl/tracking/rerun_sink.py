"""``run.rrd``: the run as a rerun recording, the same records the MCAP sink receives.

One ``rr.RecordingStream`` per run (never the global one: several runs may share a process),
named after env, method and seed, with the resolved config as recording properties. Two
timelines: ``iteration`` (the global policy iteration, a sequence) and ``wall_time``.

Entity paths (the default blueprint saved in the file lays them out):

- ``metrics/R_ave``, ``metrics/R_bar_ave``, ``metrics/forgetting``: at each test
- ``train/return``, ``train/loss/<name>`` (every ``loss_<name>`` key), ``train/grad_norm``
- ``context/period``, ``context/K``, ``context/assigned``, ``context/true``,
  ``context/posterior`` (bar chart): at each period start
- ``test/returns`` (bar chart, one bar per task) and ``test/per_task`` (one line per task)
- ``context/map/tasks``, ``context/map/centroids``, ``context/map/current``,
  ``context/map/all_tasks``: 2-D points coloured by assigned context
- ``events``: period starts, new contexts, ``/event`` records; ``logs/dacorl``: log lines
- ``run/config``, ``run/summary``: text documents
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from dacorl.tracking.base import Sink

log = logging.getLogger("dacorl")

APPLICATION_ID = "dacorl"
VIEWER_PORT = 9876  # rerun's default: `rerun` started by hand listens there too
LIVE_FLUSH_TIMEOUT_S = 2.0
#: /train keys that index the record rather than measure something
_TRAIN_IDS = {"global_iteration", "period", "iteration", "context", "wall_time_s"}
_LEVELS = {"WARNING": "WARN", "CRITICAL": "CRITICAL", "ERROR": "ERROR", "INFO": "INFO",
           "DEBUG": "DEBUG"}


def _flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    """Dotted keys -> plain values; lists become JSON text so one key holds one value."""
    out: dict[str, Any] = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(_flatten(v, f"{prefix}{k}."))
        return out
    key = prefix[:-1]
    if isinstance(d, bool | int | float | str):
        out[key] = d
    else:
        out[key] = json.dumps(d, default=str)
    return out


def _pca2(x: np.ndarray, extra: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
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


def default_blueprint(map_title: str) -> rrb.Blueprint:
    """The layout ``rerun run.rrd`` opens with."""
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(
                rrb.TimeSeriesView(name="Test return: R_ave, running R-bar_ave",
                                   origin="/metrics",
                                   contents=["/metrics/R_ave", "/metrics/R_bar_ave"]),
                rrb.TimeSeriesView(name="Forgetting so far", origin="/metrics/forgetting"),
                rrb.TimeSeriesView(name="Training return", origin="/train/return"),
                rrb.TimeSeriesView(name="Losses", origin="/train",
                                   contents=["/train/loss/**", "/train/grad_norm"]),
            ),
            rrb.Horizontal(
                rrb.BarChartView(name="Per-task test returns (latest test)",
                                 origin="/test/returns"),
                rrb.TimeSeriesView(name="Per-task test returns", origin="/test/per_task"),
                rrb.TimeSeriesView(name="Period, K_t, context", origin="/context",
                                   contents=["/context/period", "/context/K",
                                             "/context/assigned", "/context/true"]),
            ),
            rrb.Horizontal(
                rrb.Spatial2DView(name=map_title, origin="/context/map"),
                rrb.BarChartView(name="Context posterior", origin="/context/posterior"),
                rrb.Tabs(
                    rrb.TextLogView(name="Events", origin="/events"),
                    rrb.TextLogView(name="Log", origin="/logs"),
                    rrb.TextDocumentView(name="Summary", origin="/run/summary"),
                    rrb.TextDocumentView(name="Config", origin="/run/config"),
                ),
                column_shares=[2, 1, 2],
            ),
            row_shares=[1, 1, 1.3],
        ),
        rrb.TimePanel(timeline="iteration"),
        collapse_panels=False,
    )


def _has_display() -> bool:
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class _LogHandler(logging.Handler):
    """Forwards log lines into this run's recording (rerun's own handler logs to whichever
    recording is the thread's default, which is not this one)."""

    def __init__(self, sink: RerunSink):
        super().__init__(level=logging.INFO)
        self.sink = sink

    def emit(self, record: logging.LogRecord) -> None:
        try:
            s = self.sink
            s._set_time(s._gi, time.time_ns())
            s.rec.log(f"logs/{record.name.replace('.', '/')}",
                      rr.TextLog(record.getMessage(),
                                 level=_LEVELS.get(record.levelname, record.levelname)))
        except Exception:  # noqa: BLE001 - logging must never take the run down
            self.handleError(record)


class RerunSink(Sink):
    """Writes ``path`` (a ``.rrd``); with ``spawn`` also streams to a live viewer."""

    def __init__(self, path: str | os.PathLike, *, name: str, iterations_per_task: int,
                 properties: dict[str, Any] | None = None, map_space: str = "feature",
                 spawn: bool = False, logger: logging.Logger | None = log):
        self.path = Path(path)
        self.ipt = int(iterations_per_task)
        self.map_space = map_space  # "feature": PCA of features; "task_params": the goals
        self.rec = rr.RecordingStream(APPLICATION_ID)
        title = ("Contexts: task goals" if map_space == "task_params"
                 else "Contexts: features (PC1, PC2)")
        self._open(default_blueprint(title), spawn)
        # our own timelines only: log_tick/log_time would duplicate wall_time in every row
        self.rec.set_log_tick_enabled(False)
        self.rec.set_log_time_enabled(False)
        self.rec.send_recording_name(name)
        if properties:
            self.rec.send_property("config", rr.AnyValues(**_flatten(properties)))
        self._viewer_ok = True
        self._gi = 0
        self._tasks: list[tuple[np.ndarray, int]] = []  # per period: map position, context
        self._n_tasks_named = 0
        self._closed = False
        self._logger = logger
        self._handler = _LogHandler(self)
        if logger is not None:
            logger.addHandler(self._handler)

    @classmethod
    def from_config(cls, cfg, path: str | os.PathLike) -> RerunSink:
        """The sink a Hydra run config asks for (``cfg.tracking.rerun_spawn`` etc.)."""
        from omegaconf import OmegaConf

        try:
            props = OmegaConf.to_container(cfg, resolve=True)
        except Exception:  # noqa: BLE001 - an unresolvable interpolation still gets recorded
            props = OmegaConf.to_container(cfg, resolve=False)
        nav1 = cfg.env.get("family") == "navigation" and cfg.env.get("nav_type") == 1
        return cls(path, name=f"{cfg.env.name} {cfg.method.name} seed{cfg.seed}",
                   iterations_per_task=cfg.protocol.iterations_per_task, properties=props,
                   map_space="task_params" if nav1 else "feature",
                   spawn=bool(cfg.tracking.get("rerun_spawn", False)))

    def _open(self, blueprint: rrb.Blueprint, spawn: bool) -> None:
        self._live = False
        if spawn:
            if not _has_display():
                log.warning("tracking.rerun_spawn: no display here; writing %s only (open it "
                            "later with `rerun %s`)", self.path, self.path)
            else:
                try:
                    rr.spawn(port=VIEWER_PORT, connect=False, recording=self.rec,
                             executable_path=rerun_cli())
                    # file and viewer both: the file stays the record of the run
                    self.rec.set_sinks(
                        rr.FileSink(self.path),
                        rr.GrpcSink(f"rerun+http://127.0.0.1:{VIEWER_PORT}/proxy"),
                        default_blueprint=blueprint)
                    self._live = True
                    return
                except Exception as e:  # noqa: BLE001 - no viewer must not stop a run
                    log.warning("tracking.rerun_spawn: could not start a viewer (%s); writing "
                                "%s only", e, self.path)
        self.rec.save(self.path, default_blueprint=blueprint)

    def _set_time(self, gi: int, time_ns: int) -> None:
        self.rec.set_time("iteration", sequence=int(gi))
        self.rec.set_time("wall_time", timestamp=np.datetime64(int(time_ns), "ns"))

    def _event(self, text: str, level: str = "INFO") -> None:
        self.rec.log("events", rr.TextLog(text, level=level))

    # ---- Sink --------------------------------------------------------------------------------
    def metadata(self, name: str, data: dict[str, str]) -> None:
        if name == "config" and "yaml" in data:
            self.rec.log("run/config", rr.TextDocument(data["yaml"]), static=True)
        elif name == "tasks" and self.map_space == "task_params" and "params" in data:
            p = np.asarray(json.loads(data["params"]), dtype=float)
            if p.ndim == 2 and p.shape[1] == 2:
                self.rec.log("context/map/all_tasks",
                             rr.Points2D(p, radii=0.01, colors=[160, 160, 160, 120]),
                             static=True)
        else:
            self.rec.send_property(name, rr.AnyValues(**{k: str(v) for k, v in data.items()}))

    def log(self, topic: str, record: dict, time_ns: int) -> None:
        if topic == "/train":
            self._train(record, time_ns)
        elif topic == "/test":
            self._test(record, time_ns)
        elif topic == "/period":
            self._period(record, time_ns)
        elif topic == "/event":
            self._gi = int(record.get("global_iteration", self._gi))
            self._set_time(self._gi, time_ns)
            self._event(f"{record.get('kind', 'event')}: {record.get('text', '')}", "WARN")
        elif topic == "/summary":
            self._summary(record, time_ns)

    def _train(self, r: dict, time_ns: int) -> None:
        self._gi = int(r["global_iteration"])
        self._set_time(self._gi, time_ns)
        log_ = self.rec.log
        for k, v in r.items():
            if k in _TRAIN_IDS or not isinstance(v, int | float) or isinstance(v, bool):
                continue
            if k == "train_return":
                log_("train/return", rr.Scalars(v))
            elif k.startswith("loss_"):
                log_(f"train/loss/{k[5:]}", rr.Scalars(v))
            else:
                log_(f"train/{k}", rr.Scalars(v))

    def _test(self, r: dict, time_ns: int) -> None:
        self._gi = int(r["global_iteration"])
        self._set_time(self._gi, time_ns)
        self.rec.log("metrics/R_ave", rr.Scalars(r["R_ave"]))
        self.rec.log("metrics/R_bar_ave", rr.Scalars(r["R_bar_ave"]))
        if r.get("forgetting") is not None:
            self.rec.log("metrics/forgetting", rr.Scalars(r["forgetting"]))
        returns = np.asarray(r["returns"], dtype=np.float64)
        if len(returns) != self._n_tasks_named:
            self._n_tasks_named = len(returns)
            self.rec.log("test/per_task",
                         rr.SeriesLines(names=[f"task {i}" for i in range(len(returns))]),
                         static=True)
        self.rec.log("test/returns", rr.BarChart(returns))
        self.rec.log("test/per_task", rr.Scalars(returns))

    def _period(self, r: dict, time_ns: int) -> None:
        p, z = int(r["period"]), int(r["context"])
        self._gi = p * self.ipt
        self._set_time(self._gi, time_ns)
        k = int(r.get("num_contexts", z + 1))
        self.rec.log("context/period", rr.Scalars(p))
        self.rec.log("context/K", rr.Scalars(k))
        self.rec.log("context/assigned", rr.Scalars(z))
        if r.get("true_context") is not None:
            self.rec.log("context/true", rr.Scalars(int(r["true_context"])))
        if r.get("posterior"):
            self.rec.log("context/posterior", rr.BarChart(np.asarray(r["posterior"], float)))
        truth = f" (true {r['true_context']})" if r.get("true_context") is not None else ""
        self._event(f"period {p} starts: context {z}{truth}, K={k}")
        if r.get("new_context"):
            self._event(f"new context {z} at period {p} (K={k})", "WARN")
        self._context_map(r, p, z)

    def _context_map(self, r: dict, p: int, z: int) -> None:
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
        cents = None
        if use_params:  # centroids in goal space: the mean goal of each context's tasks
            ks = sorted(set(ctx.tolist()))
            cents_ids = np.array(ks)
            cents = np.stack([x[ctx == k].mean(axis=0) for k in ks])
        elif r.get("centroids"):
            cents = np.asarray(r["centroids"], dtype=float)
            cents_ids = np.arange(len(cents))
            if cents.ndim != 2 or cents.shape[1] != x.shape[1]:
                cents = None
        if use_params and x.shape[1] == 2:
            pos, cpos = x, cents
        else:
            pos, cpos = _pca2(x, cents)
        self.rec.log("context/map/tasks",
                     rr.Points2D(pos, class_ids=ctx, radii=0.02,
                                 labels=[f"T{i}: c{c}" for i, c in enumerate(ctx)]))
        self.rec.log("context/map/current",
                     rr.Points2D(pos[-1:], class_ids=ctx[-1:], radii=0.04,
                                 labels=[f"period {p}: c{z}"]))
        if cpos is not None:
            self.rec.log("context/map/centroids",
                         rr.Points2D(cpos, class_ids=cents_ids, radii=0.035,
                                     labels=[f"c{k}" for k in cents_ids]))

    def _summary(self, s: dict, time_ns: int) -> None:
        self._gi = int(s.get("iterations", self._gi))
        self._set_time(self._gi, time_ns)

        def fmt(v):
            return f"{v:.4g}" if isinstance(v, float) else str(v)

        keys = ("env", "method", "seed", "protocol", "R_bar_ave", "forgetting",
                "initial_performance", "generalization", "num_contexts", "ari", "iterations",
                "wall_time_s")
        rows = "\n".join(f"| {k} | {fmt(s[k])} |" for k in keys if k in s)
        self.rec.log("run/summary",
                     rr.TextDocument(f"| key | value |\n|---|---|\n{rows}\n",
                                     media_type="text/markdown"))
        self._event(f"run finished: R_bar_ave {fmt(s.get('R_bar_ave'))}, "
                    f"K_T {s.get('num_contexts')}")

    def flush(self) -> None:
        if not self._live:
            # blocks until everything logged so far is in the file: a SIGKILL keeps it
            self.rec.flush()
            return
        # A closed or unreachable viewer makes every blocking flush fail after about a second
        # (the file sink is flushed all the same); stop waiting for it after the first failure.
        try:
            self.rec.flush(timeout_sec=LIVE_FLUSH_TIMEOUT_S if self._viewer_ok else 0.0)
        except RuntimeError as e:
            if self._viewer_ok:
                self._viewer_ok = False
                log.warning("rerun viewer unreachable (%s); still writing %s, no longer "
                            "waiting for the viewer", e, self.path)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self._logger is not None:
            self._logger.removeHandler(self._handler)
        if self._live:
            try:
                self.rec.flush(timeout_sec=LIVE_FLUSH_TIMEOUT_S if self._viewer_ok else 0.0)
            except RuntimeError:
                pass  # an unreachable viewer; the file is flushed regardless
        else:
            self.rec.flush()
        self.rec.disconnect()  # writes the footer (the chunk manifest)


def rerun_cli() -> str | None:
    """The ``rerun`` executable next to this interpreter, else on PATH."""
    exe = Path(sys.executable).with_name("rerun")
    return str(exe) if exe.exists() else shutil.which("rerun")
