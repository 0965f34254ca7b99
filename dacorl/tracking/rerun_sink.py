"""``run.rrd``: the run as a rerun recording, the same records the MCAP sink receives.

One ``rr.RecordingStream`` per run (never the global one: several runs may share a process),
named after env, method and seed, with the resolved config as recording properties. Two
timelines: ``iteration`` (the global policy iteration, a sequence) and ``wall_time``. The layout
saved in the file is :func:`dacorl.tracking.rerun_blueprint.run_blueprint`.

Entity paths: ``metrics/`` (each test), ``train/`` (each iteration, sent as columns at each
flush), ``test/`` (the latest test's bars, the tasks x tests heatmaps and the transfer matrix:
:class:`~dacorl.tracking.rerun_draw.Heatmaps`), ``context/`` (K_t, the ARI so far, the
posterior, the map and a legend: :class:`~dacorl.tracking.rerun_draw.Contexts`), ``behaviour/``
(navigation: the period's task and the paths of ``/episodes`` records; MuJoCo: a test
episode per period as video, ``behaviour/video``: :mod:`dacorl.tracking.video`), ``events``,
``logs/dacorl``, ``run/config``, ``run/summary``; the root's ``AnnotationContext`` names and
colours context k ``c<k>``. The table is in docs/record.md.

A finished run's file is compacted when the sink closes (:mod:`dacorl.tracking.rrd_compact`);
a killed run's file is what the flushes (one per test) wrote.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from datetime import timedelta
from pathlib import Path
from typing import Any

import rerun as rr
import rerun.blueprint as rrb

from dacorl.tracking.base import Sink
from dacorl.tracking.rerun_blueprint import run_blueprint
from dacorl.tracking.rerun_draw import Behaviour, Contexts, Heatmaps
from dacorl.tracking.rerun_logs import LogHandler, flatten
from dacorl.tracking.rerun_style import ANNOTATED, context_annotation
from dacorl.tracking.rerun_topics import TopicLogging
from dacorl.tracking.rrd_compact import compact_rrd, rerun_cli
from dacorl.tracking.video import VideoLike, enabled_video

__all__ = ["RerunSink", "default_blueprint", "rerun_cli"]

log = logging.getLogger("dacorl")

APPLICATION_ID = "dacorl"
VIEWER_PORT = 9876  # rerun's default: `rerun` started by hand listens there too
LIVE_FLUSH_TIMEOUT_S = 2.0
#: Writing a file only, chunks are cut at the flushes (one per test), not every 200 ms: fewer,
#: larger chunks (a live viewer keeps rerun's default tick)
FILE_BATCHER = dict(flush_tick=timedelta(seconds=3600), flush_num_bytes=8 << 20)


def default_blueprint(map_title: str, **kw) -> rrb.Blueprint:
    """The layout ``rerun run.rrd`` opens with (:func:`run_blueprint`)."""
    return run_blueprint(map_title, **kw)


def _has_display() -> bool:
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _blueprint(
    map_space: str, num_tasks: int | None, nav_type: int | None, video: VideoLike
) -> rrb.Blueprint:
    """The layout saved in the file, titled for the context map's space."""
    title = (
        "Contexts: task goals" if map_space == "task_params" else "Contexts: features (PC1, PC2)"
    )
    return run_blueprint(
        title, num_tasks=num_tasks, behaviour=nav_type is not None, video=video is not None
    )


def _behaviour(rec: rr.RecordingStream, nav_type: int | None, video: VideoLike) -> Behaviour | None:
    """The behaviour view: navigation's scene and paths, or MuJoCo's video, or none."""
    return (
        Behaviour(rec, nav_type)
        if nav_type is not None
        else Behaviour(rec, 0, video=video)
        if video is not None
        else None
    )


class RerunSink(TopicLogging, Sink):
    """Writes ``path`` (a ``.rrd``); with ``spawn`` also streams to a live viewer.

    ``num_tasks`` and ``eval_every`` frame the heatmaps (optional); ``nav_type`` (navigation)
    turns on the behaviour view, as ``video`` (MuJoCo: ``tracking.video``, if enabled) does;
    ``compact``: compact the file when the sink closes."""

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        name: str,
        iterations_per_task: int,
        properties: dict[str, Any] | None = None,
        map_space: str = "feature",
        spawn: bool = False,
        logger: logging.Logger | None = log,
        num_tasks: int | None = None,
        eval_every: int | None = None,
        nav_type: int | None = None,
        compact: bool = True,
        video: VideoLike = None,
    ):
        self.path = Path(path)
        self.ipt = int(iterations_per_task)
        self.map_space = map_space  # "feature": PCA of features; "task_params": the goals
        self.compact = compact
        tpp = self.ipt // int(eval_every) if eval_every else None
        live = spawn and _has_display()
        batcher = None if live else rr.ChunkBatcherConfig(**FILE_BATCHER)
        self.rec = rr.RecordingStream(APPLICATION_ID, batcher_config=batcher)
        video = enabled_video(video) if nav_type is None else None
        self._open(_blueprint(map_space, num_tasks, nav_type, video), spawn)
        self._start_recording(name, properties)
        self._annotated = ANNOTATED
        self._viewer_ok = True
        self._gi = 0
        self._train_cols: dict[str, tuple[list, list, list]] = {}
        self._closed = False
        self._heat = Heatmaps(self.rec, tpp, num_tasks)
        self._ctx = Contexts(self.rec, map_space)
        self._behaviour = _behaviour(self.rec, nav_type, video)
        self._set_time(0, time.time_ns())
        self.rec.log(
            "run/summary",
            rr.TextDocument(
                f"**{name}**: running. The summary appears here when the run finishes.",
                media_type="text/markdown",
            ),
        )
        self._logger = logger
        self._handler = LogHandler(self)
        if logger is not None:
            logger.addHandler(self._handler)

    def _start_recording(self, name: str, properties: dict[str, Any] | None) -> None:
        """The recording's name, the config as its properties, the contexts' annotation."""
        # our own timelines only: log_tick/log_time would duplicate wall_time in every row
        self.rec.set_log_tick_enabled(False)
        self.rec.set_log_time_enabled(False)
        self.rec.send_recording_name(name)
        if properties:
            self.rec.send_property("config", rr.AnyValues(**flatten(properties)))
        self.rec.log("/", context_annotation(), static=True)

    @classmethod
    def from_config(cls, cfg, path: str | os.PathLike) -> RerunSink:
        """The sink a Hydra run config asks for (``cfg.tracking.rerun_spawn`` etc.)."""
        from omegaconf import OmegaConf

        try:
            props = OmegaConf.to_container(cfg, resolve=True)
        except Exception:  # noqa: BLE001 - an unresolvable interpolation still gets recorded
            props = OmegaConf.to_container(cfg, resolve=False)
        nav = cfg.env.get("family") == "navigation"
        nav1 = nav and cfg.env.get("nav_type") == 1
        tasks = cfg.get("tasks")
        return cls(
            path,
            name=f"{cfg.env.name} {cfg.method.name} seed{cfg.seed}",
            iterations_per_task=cfg.protocol.iterations_per_task,
            properties=props,
            map_space="task_params" if nav1 else "feature",
            spawn=bool(cfg.tracking.get("rerun_spawn", False)),
            num_tasks=int(tasks.num_tasks) if tasks is not None else None,
            eval_every=int(cfg.protocol.eval_every),
            nav_type=int(cfg.env.nav_type) if nav else None,
            compact=bool(cfg.tracking.get("rerun_compact", True)),
            video=cfg.tracking.get("video") if cfg.env.get("family") == "locomotion" else None,
        )

    def _open(self, blueprint: rrb.Blueprint, spawn: bool) -> None:
        self._live = False
        if spawn:
            if not _has_display():
                log.warning(
                    "tracking.rerun_spawn: no display here; writing %s only (open it "
                    "later with `rerun %s`)",
                    self.path,
                    self.path,
                )
            else:
                try:
                    rr.spawn(
                        port=VIEWER_PORT,
                        connect=False,
                        recording=self.rec,
                        executable_path=rerun_cli(),
                    )
                    # file and viewer both: the file stays the record of the run
                    self.rec.set_sinks(
                        rr.FileSink(self.path),
                        rr.GrpcSink(f"rerun+http://127.0.0.1:{VIEWER_PORT}/proxy"),
                        default_blueprint=blueprint,
                    )
                    self._live = True
                    return
                except Exception as e:  # noqa: BLE001 - no viewer must not stop a run
                    log.warning(
                        "tracking.rerun_spawn: could not start a viewer (%s); writing %s only",
                        e,
                        self.path,
                    )
        self.rec.save(self.path, default_blueprint=blueprint)

    def flush(self) -> None:
        self._send_train()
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
                log.warning(
                    "rerun viewer unreachable (%s); still writing %s, no longer "
                    "waiting for the viewer",
                    e,
                    self.path,
                )

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self._logger is not None:
            self._logger.removeHandler(self._handler)
        self._send_train()
        if self._behaviour is not None:
            self._behaviour.close()  # the video's OpenGL context
        if self._live:
            try:
                self.rec.flush(timeout_sec=LIVE_FLUSH_TIMEOUT_S if self._viewer_ok else 0.0)
            except RuntimeError:
                pass  # an unreachable viewer; the file is flushed regardless
        else:
            self.rec.flush()
        self.rec.disconnect()  # writes the footer (the chunk manifest)
        if self.compact and self.path.exists():
            done, what = compact_rrd(self.path)
            (log.debug if done else log.warning)("%s: %s", self.path, what)
