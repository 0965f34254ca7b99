"""MuJoCo runs: one test episode per period rendered into run.rrd (``behaviour/video``), within
the ``tracking.video`` size budget; off gives no video; a bad value stops with one line."""

import io
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from dacorl.tracking import read_mcap
from dacorl.tracking.check import check_run
from dacorl.tracking.rerun_sink import RerunSink, rerun_cli
from dacorl.tracking.video import frame_indices, within_budget

REPO = Path(__file__).resolve().parents[3]
TRAIN = [sys.executable, str(REPO / "launch" / "train.py")]


def _frames(path: Path, entity: str = "/behaviour/video") -> dict[int, list[bytes]]:
    """iteration -> the JPEG frames logged at it, read back with rerun's own reader."""
    from rerun.chunk import RrdReader

    out: dict[int, list[bytes]] = {}
    for c in RrdReader(path).stream():
        if c.entity_path != entity:
            continue
        rb = c.to_record_batch()
        if "EncodedImage:blob" not in rb.schema.names:
            continue  # the static placement
        for it, blob in zip(
            rb.column("iteration").to_pylist(),
            rb.column("EncodedImage:blob").to_pylist(),
            strict=True,
        ):
            out.setdefault(int(it), []).append(bytes(blob[0]))
    return out


@pytest.fixture(scope="module")
def hopper_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("video") / "hopper"
    subprocess.run(
        [*TRAIN, "env=hopper", "protocol=smoke", "progress=false", f"hydra.run.dir={out}"],
        cwd=REPO,
        check=True,
        capture_output=True,
        timeout=300,
    )
    return out


def test_run_records_a_video_per_period_within_budget(hopper_run):
    frames = _frames(hopper_run / "run.rrd")
    topics, _ = read_mcap(hopper_run / "metrics.mcap")
    eps = topics["/episodes"]
    assert len(eps) == 6 and sorted(frames) == [e["global_iteration"] for e in eps]
    for e in eps:  # the MCAP record: the states the frames come from, no pictures
        assert e["env"] == "hopper" and len(e["qpos"]) == e["steps"] + 1
        assert len(e["x_velocity"]) == e["steps"] and len(e["qpos"][0]) == 6
        blobs = frames[e["global_iteration"]]
        assert 1 <= len(blobs) <= min(40, e["steps"] + 1)
        assert sum(map(len, blobs)) <= 120_000  # tracking.video.max_kb
    for blobs in frames.values():
        first, last = (np.asarray(Image.open(io.BytesIO(b))) for b in (blobs[0], blobs[-1]))
        assert first.shape == (120, 160, 3)
        assert first.std() > 20 and last.std() > 20  # a scene, not a blank frame
    from dacorl.tracking.rerun_blueprint import read_blueprint

    views = read_blueprint(hopper_run / "run.rrd")["views"].values()
    assert [v["origin"] for v in views if v["name"].startswith("Behaviour")] == ["/behaviour"]
    assert check_run(hopper_run)[0] == 0
    p = subprocess.run(
        [rerun_cli(), "rrd", "verify", str(hopper_run / "run.rrd")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr


def _sink(path: Path, video) -> RerunSink:
    return RerunSink(path, name="t", iterations_per_task=4, logger=None, video=video)


def test_off_gives_no_video_and_the_budget_drops_frames(hopper_run, tmp_path):
    eps = read_mcap(hopper_run / "metrics.mcap")[0]["/episodes"]
    longest = max(eps, key=lambda e: e["steps"])
    for name, video in (("off", {"enabled": False}), ("small", {"max_kb": 8})):
        sink = _sink(tmp_path / f"{name}.rrd", video)
        sink.log("/episodes", longest, time.time_ns())
        sink.close()
    assert _frames(tmp_path / "off.rrd") == {}
    (small,) = _frames(tmp_path / "small.rrd").values()
    assert sum(map(len, small)) <= 8_000 and len(small) >= 1


def test_frame_selection():
    assert frame_indices(5, 40).tolist() == [0, 1, 2, 3, 4]
    idx = frame_indices(101, 40)
    assert len(idx) == 40 and idx[0] == 0 and idx[-1] == 100
    assert frame_indices(101, 1).tolist() == [100]
    keep = within_budget([b"x" * 10] * 9, 45)
    assert keep[-1] == 8 and len(keep) * 10 <= 45
    assert within_budget([b"x" * 10] * 3, 5) == [2]


@pytest.mark.parametrize(
    "override,needle",
    [
        (
            "tracking.video.jpeg_quality=0",
            "tracking.video.jpeg_quality must be an integer in [1, 95] (got 0)",
        ),
        ("tracking.video.max_kb=0", "tracking.video.max_kb must be >= 1 (kB per period)"),
    ],
)
def test_bad_value_stops_with_one_line(tmp_path, override, needle):
    import re

    from dacorl.config import ConfigError, compose_config, validate

    cfg = compose_config(["env=hopper", "protocol=smoke", override])
    with pytest.raises(ConfigError, match=re.escape(needle)):
        validate(cfg)
    if "quality" in override:  # and as a user sees it
        run_dir = tmp_path / "r"
        proc = subprocess.run(
            [*TRAIN, "env=hopper", "protocol=smoke", override, f"hydra.run.dir={run_dir}"],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert proc.returncode != 0 and needle in proc.stderr
        assert "Traceback" not in proc.stderr and not run_dir.exists()
