"""``behaviour/video``: a MuJoCo test episode per period, rendered into ``run.rrd``.

The ``/episodes`` record of a MuJoCo period (:func:`dacorl.tracking.episodes.
locomotion_episode`) holds the episode's joint positions per step; here they are rendered off
screen (:class:`dacorl.envs.locomotion_gym.StateRenderer`: EGL or OSMesa, no display) and
logged as JPEG frames (``rr.EncodedImage``), so only the rerun recording holds pictures and
``metrics.mcap`` keeps the small record they come from.

Frames: at most ``max_frames`` evenly spaced states (the first and the last kept), JPEG at
``jpeg_quality``; while they exceed ``max_kb`` kB, every other frame is dropped (the last
kept). Each frame is at ``iteration`` = the period's last test (the view shows the episode's
last frame there) and on the ``episode_time`` timeline (a duration) at ``slot * period + t *
dt``, ``slot`` the episode's length rounded up plus a second: playing ``episode_time`` shows
every period's episode in turn, in real time. A caption (period, target velocity, head,
return) is at ``behaviour/caption``. The image is placed in a 1-unit-wide box centred on
the origin, so a view frames it as it frames the navigation area.
"""

from __future__ import annotations

import io
import logging
import math
import time
from collections.abc import Mapping
from typing import Any

import numpy as np
import rerun as rr
from PIL import Image

from dacorl.config import VideoConfig

log = logging.getLogger("dacorl")

TIMELINE = "episode_time"


#: ``tracking.video`` as a sink takes it: the config node (or any mapping) or the dataclass
VideoLike = Mapping[str, Any] | VideoConfig | None


def video_settings(cfg_video: VideoLike) -> VideoConfig:
    """``tracking.video`` (a DictConfig, a mapping or None: the defaults) as a VideoConfig."""
    if cfg_video is None:
        return VideoConfig()
    if isinstance(cfg_video, VideoConfig):
        return cfg_video
    fields = VideoConfig.__dataclass_fields__
    return VideoConfig(**{k: cfg_video[k] for k in fields if k in cfg_video})


def enabled_video(cfg_video: VideoLike) -> VideoConfig | None:
    """The settings when a video is asked for (given and enabled), else None."""
    v = None if cfg_video is None else video_settings(cfg_video)
    return v if v is not None and v.enabled else None


def frame_indices(states: int, max_frames: int) -> np.ndarray:
    """At most ``max_frames`` of ``states`` indices, evenly spaced, first and last included."""
    if states <= max_frames:
        return np.arange(states)
    if max_frames == 1:
        return np.array([states - 1])
    return np.unique(np.round(np.linspace(0, states - 1, max_frames)).astype(int))


def encode_jpeg(frames: np.ndarray, quality: int) -> list[bytes]:
    out = []
    for f in frames:
        buf = io.BytesIO()
        Image.fromarray(f).save(buf, format="JPEG", quality=int(quality))
        out.append(buf.getvalue())
    return out


def within_budget(blobs: list[bytes], max_bytes: int) -> list[int]:
    """Positions of ``blobs`` kept: all, or every other one (the last kept) until the total
    is at most ``max_bytes`` (a single frame at least)."""
    keep = list(range(len(blobs)))
    while len(keep) > 1 and sum(len(blobs[i]) for i in keep) > max_bytes:
        last = keep[-1]
        keep = keep[::2]
        if keep[-1] != last:
            keep[-1] = last  # the episode's end stays: where it fell or where the time ran out
    return keep


class EpisodeVideo:
    """Renders ``/episodes`` records that carry ``qpos`` into ``<root>/video`` (and its
    caption into ``<root>/caption``) of ``rec``. The
    renderer (an OpenGL context) is made at the first record and freed by :meth:`close`; if
    it cannot be made (no EGL here), a warning says so once and no video is logged."""

    def __init__(
        self, rec: rr.RecordingStream, root: str = "behaviour", settings: VideoConfig | None = None
    ):
        self.rec, self.root, self.entity = rec, root, f"{root}/video"
        self.s = settings or VideoConfig()
        self._renderer = None
        self._env: str | None = None
        self._failed = False
        self.logged: list[dict] = []  # per record: period, frames, bytes, seconds

    def _renderer_for(self, env: str):
        if self._renderer is not None and self._env == env:
            return self._renderer
        from dacorl.envs.locomotion_gym import StateRenderer

        self.close()
        try:
            self._renderer = StateRenderer(env, self.s.width, self.s.height)
        except Exception as e:  # noqa: BLE001 - no OpenGL must not stop a run
            self._failed = True
            log.warning(
                "tracking.video: cannot render %s off screen (%s: %s); no video in "
                "the recording (MUJOCO_GL=egl or osmesa needs libEGL / libOSMesa)",
                env,
                type(e).__name__,
                e,
            )
            return None
        self._env = env
        w, h = self.s.width, self.s.height
        self.rec.log(
            self.entity,
            rr.Transform3D(translation=[-0.5, -0.5 * h / w, 0], scale=1.0 / w),
            static=True,
        )
        return self._renderer

    def log(self, r: dict, time_ns: int | None = None) -> dict | None:
        """Render and log the episode of ``r``; returns what was logged (None: nothing)."""
        if not self.s.enabled or self._failed or not r.get("qpos") or not r.get("env"):
            return None
        t0 = time.perf_counter()
        renderer = self._renderer_for(str(r["env"]))
        if renderer is None:
            return None
        qpos = np.asarray(r["qpos"], dtype=np.float64)
        idx = frame_indices(len(qpos), self.s.max_frames)
        blobs = encode_jpeg(renderer.render(qpos[idx]), self.s.jpeg_quality)
        keep = within_budget(blobs, self.s.max_kb * 1000)
        idx, blobs = idx[keep], [blobs[i] for i in keep]
        self._send(r, idx, blobs, time_ns)
        done = {
            "period": int(r.get("period", 0)),
            "frames": len(blobs),
            "bytes": sum(map(len, blobs)),
            "seconds": time.perf_counter() - t0,
        }
        self.logged.append(done)
        return done

    def _send(self, r: dict, idx: np.ndarray, blobs: list[bytes], time_ns: int | None) -> None:
        dt, p = float(r.get("dt", 0.01)), int(r.get("period", 0))
        horizon = int(r.get("horizon", len(r["qpos"]) - 1))
        slot = math.ceil(horizon * dt) + 1.0
        n = len(blobs)
        times = slot * p + idx * dt

        def indexes(k: int, t: np.ndarray) -> list:
            cols = [
                rr.TimeColumn("iteration", sequence=[int(r.get("global_iteration", 0))] * k),
                rr.TimeColumn(TIMELINE, duration=t),
            ]
            if time_ns is not None:
                cols.append(
                    rr.TimeColumn(
                        "wall_time", timestamp=np.full(k, int(time_ns), dtype="datetime64[ns]")
                    )
                )
            return cols

        self.rec.send_columns(
            self.entity,
            indexes=indexes(n, times),
            columns=rr.EncodedImage.columns(blob=blobs, media_type=["image/jpeg"] * n),
        )
        keys, rets = r.get("policy_keys") or [0], r.get("returns") or [float("nan")]
        label = (
            f"period {p}: v_g {float(r.get('target_velocity', math.nan)):.2f}, "
            f"c{int(keys[0])}, return {float(rets[0]):.1f}, {int(r.get('steps', 0))} "
            "steps"
        )
        y = -0.5 * self.s.height / self.s.width - 0.06  # centred above the frames
        self.rec.send_columns(
            f"{self.root}/caption",
            indexes=indexes(1, times[:1]),
            columns=rr.Points2D.columns(
                positions=[[0.0, y]], radii=[0.0], labels=[label], colors=[[80, 80, 80]]
            ),
        )

    def close(self) -> None:
        if self._renderer is not None:
            try:
                self._renderer.close()
            finally:
                self._renderer, self._env = None, None
