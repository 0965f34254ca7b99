"""The run's records: run.rrd and metrics.mcap hold the same values, survive a SIGKILL up to
the last flush, and a truncated file is recovered with the loss reported."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from omegaconf import OmegaConf

from bench.logging_cost import quick_run_records
from dacorl.tracking import McapSink, make_sinks, read_mcap, recover_mcap
from dacorl.tracking.check import check_run, main, recover_rrd
from dacorl.tracking.rerun_sink import RerunSink, rerun_cli

REPO = Path(__file__).resolve().parents[3]
TRAIN = [sys.executable, str(REPO / "launch" / "train.py")]


def _rrd_series(path: Path, entity: str):
    """(iterations, values) of a scalar entity, read with rerun's own reader."""
    from rerun.chunk import RrdReader

    store = RrdReader(path).stream().collect()
    df = store.reader(index="iteration", contents=[entity]).to_pandas()
    col = f"{entity}:Scalars:scalars"
    df = df[df[col].notna()].sort_values("iteration")
    return df["iteration"].tolist(), [list(v) for v in df[col]]


def _rrd_image(path: Path, entity: str, dtype) -> np.ndarray:
    """The latest image (DepthImage or SegmentationImage) of an entity, as an array."""
    from rerun.chunk import RrdReader

    for c in RrdReader(path).stream():
        if c.entity_path != entity:
            continue
        rb = c.to_record_batch()
        kind = next(n.split(":")[0] for n in rb.schema.names if n.endswith(":buffer"))
        fmt = rb.column(f"{kind}:format").to_pylist()[-1][0]
        buf = bytes(rb.column(f"{kind}:buffer").to_pylist()[-1][0])
        return np.frombuffer(buf, dtype=dtype).reshape(fmt["height"], fmt["width"])
    raise KeyError(entity)


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("smoke")
    subprocess.run(
        [*TRAIN, "protocol=smoke", "progress=false", f"hydra.run.dir={out}"],
        cwd=REPO,
        check=True,
        capture_output=True,
        timeout=300,
    )
    return out


def test_rrd_r_ave_equals_summary(smoke_run):
    summary = json.loads((smoke_run / "summary.json").read_text())
    its, vals = _rrd_series(smoke_run / "run.rrd", "/metrics/R_ave")
    assert its == summary["eval_iterations"]
    assert [v[0] for v in vals] == summary["R_ave"]


def test_rrd_verify_accepts_file(smoke_run):
    p = subprocess.run(
        [rerun_cli(), "rrd", "verify", str(smoke_run / "run.rrd")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stdout + p.stderr


def test_rrd_has_blueprint_name_and_config(smoke_run):
    from rerun.chunk import RrdReader

    r = RrdReader(smoke_run / "run.rrd")
    assert r.blueprints(), "no default blueprint saved in the file"
    text = r.stream().collect().summary()
    for entity in (
        "/__properties/config",
        "/__properties/versions",
        "/train/return",
        "/train/loss/rl",
        "/test/returns",
        "/test/heatmap/returns",
        "/test/heatmap/heads",
        "/test/transfer/matrix",
        "/context/K",
        "/context/ari",
        "/context/posterior/bars",
        "/context/legend",
        "/context/map/tasks",
        "/context/map/centroids",
        "/behaviour/goal",
        "/events",
        "/logs/dacorl",
        "/run/summary",
    ):
        assert entity in text, entity
    for gone in ("/test/per_task", "/context/period", "/context/assigned", "/context/true"):
        assert gone not in text, gone
    assert "'seed'" in text and "'tracking.rerun'" in text  # config keys as properties


def test_mcap_reads_back_same_values(smoke_run):
    summary = json.loads((smoke_run / "summary.json").read_text())
    topics, meta = read_mcap(smoke_run / "metrics.mcap")
    assert [r["R_ave"] for r in topics["/test"]] == summary["R_ave"]
    assert topics["/summary"][0]["R_bar_ave"] == summary["R_bar_ave"]
    assert {"config", "versions", "git", "tasks"} <= set(meta)
    # the per-task returns agree between the two files: the tasks x tests heatmap (float16)
    heat = _rrd_image(smoke_run / "run.rrd", "/test/heatmap/returns", np.float16)
    np.testing.assert_allclose(
        heat, np.array([r["returns"] for r in topics["/test"]]).T, rtol=2e-3, atol=2e-2
    )
    # K_t and the ARI so far: the summary's at the end
    _, k = _rrd_series(smoke_run / "run.rrd", "/context/K")
    _, ari = _rrd_series(smoke_run / "run.rrd", "/context/ari")
    assert k[-1][0] == summary["num_contexts"]
    assert ari[-1][0] == pytest.approx(summary["ari"])
    _, train = _rrd_series(smoke_run / "run.rrd", "/train/return")
    assert [v[0] for v in train] == [r["train_return"] for r in topics["/train"]]


def test_check_complete_run(smoke_run, capsys):
    assert main([str(smoke_run)]) == 0
    out = capsys.readouterr().out
    assert "metrics.mcap: complete" in out and "run.rrd: complete" in out


@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_sigkill_keeps_tests_up_to_last_flush(tmp_path):
    out = tmp_path / "killed"
    proc = subprocess.Popen(
        [
            *TRAIN,
            "protocol=smoke",
            "protocol.iterations_per_task=200",
            "protocol.eval_every=10",
            "progress=false",
            f"hydra.run.dir={out}",
        ],
        cwd=REPO,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 240
        n = 0
        # the third test in the MCAP means both sinks finished flushing the second
        while n < 3:
            assert proc.poll() is None, "run ended before it could be killed"
            assert time.monotonic() < deadline, "no third test in time"
            time.sleep(0.1)
            if (out / "metrics.mcap").exists():
                n = len(recover_mcap(out / "metrics.mcap").topics.get("/test", []))
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
    m = recover_mcap(out / "metrics.mcap")
    assert not m.complete
    tests = m.topics["/test"]
    assert len(tests) >= 3
    assert [t["global_iteration"] for t in tests] == [10 * (i + 1) for i in range(len(tests))]
    assert "truncated" in m.describe() and "footer missing" in m.describe()

    r = recover_rrd(out / "run.rrd")
    assert r.readable and not r.complete and r.last_test >= 20
    its, vals = _rrd_series(out / "run.rrd", "/metrics/R_ave")
    assert len(its) >= 2
    by_it = {t["global_iteration"]: t["R_ave"] for t in tests}
    assert [v[0] for v in vals] == [by_it[i] for i in its]

    status, lines = check_run(out)
    assert status == 1
    report = "\n".join(lines)
    assert "metrics.mcap: truncated; recovered" in report
    assert "summary.json: missing" in report and "of 1200" in report


def _messages_in_records_ending_by(path: Path, limit: int) -> int:
    """How many messages lie in top-level records that end at or before byte ``limit``."""
    n = 0
    with open(path, "rb") as f:
        for rec in StreamReader(f, emit_chunks=True).records:
            if f.tell() > limit:
                break
            if isinstance(rec, Chunk):
                n += sum(isinstance(r, Message) for r in breakup_chunk(rec))
            elif isinstance(rec, Message):
                n += 1
    return n


def test_truncated_mcap_recovered_to_last_chunk(smoke_run, tmp_path):
    full = smoke_run / "metrics.mcap"
    data = full.read_bytes()
    all_msgs = recover_mcap(full)
    for frac in (0.35, 0.7, 0.95):
        cut = tmp_path / f"cut{frac}.mcap"
        cut.write_bytes(data[: int(len(data) * frac)])
        m = recover_mcap(cut)
        assert not m.complete and m.error
        assert m.num_messages == _messages_in_records_ending_by(full, int(len(data) * frac))
        for topic, recs in m.topics.items():  # a prefix of what the whole file holds
            assert recs == all_msgs.topics[topic][: len(recs)]
        assert m.lost_bytes > 0
        assert "truncated" in m.describe() and "footer missing" in m.describe()
        topics, _ = read_mcap(cut)  # the analysis reader does not fail either
        assert sum(map(len, topics.values())) == m.num_messages


@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_truncated_rrd_salvaged(smoke_run, tmp_path):
    data = (smoke_run / "run.rrd").read_bytes()
    cut = tmp_path / "run.rrd"
    cut.write_bytes(data[: len(data) // 2])
    r = recover_rrd(cut)
    assert r.readable and r.salvaged and not r.complete
    assert r.last_test is not None and r.rows > 0
    assert "truncated; recovered" in r.describe()
    assert cut.read_bytes() == data[: len(data) // 2]  # the file itself is left alone


def test_make_sinks_rerun_switch(tmp_path):
    cfg = OmegaConf.create({"tracking": {"rerun": False, "rerun_spawn": False}})
    sinks = make_sinks(cfg, tmp_path)
    assert [type(s) for s in sinks] == [McapSink]
    for s in sinks:
        s.close()
    assert not (tmp_path / "run.rrd").exists()


@pytest.mark.parametrize("space", ["feature", "task_params"])
def test_rerun_sink_context_map(tmp_path, space):
    from rerun.chunk import RrdReader

    sink = RerunSink(
        tmp_path / "r.rrd", name="t", iterations_per_task=10, map_space=space, logger=None
    )
    for topic, rec in quick_run_records(num_tasks=6, iterations_per_task=10, eval_every=5):
        if topic is None:
            sink.flush()
        else:
            sink.log(topic, rec, time.time_ns())
    sink.close()
    store = RrdReader(tmp_path / "r.rrd").stream().collect()
    df = store.reader(index="iteration", contents=["/context/map/**"]).to_pandas()
    pos = df["/context/map/tasks:Points2D:positions"].dropna()
    assert len(pos) == 6 and len(pos.iloc[-1]) == 6  # all tasks so far, at each period
    assert np.isfinite(np.stack(pos.iloc[-1])).all()
    assert df["/context/map/centroids:Points2D:positions"].notna().sum() == 6


def test_spawn_without_display_writes_file(tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if not sys.platform.startswith("linux"):
        pytest.skip("the headless guard applies on Linux")
    sink = RerunSink(tmp_path / "s.rrd", name="t", iterations_per_task=1, spawn=True, logger=None)
    sink.log(
        "/test",
        {
            "global_iteration": 1,
            "returns": [1.0],
            "R_ave": 1.0,
            "R_bar_ave": 1.0,
            "forgetting": None,
        },
        time.time_ns(),
    )
    sink.close()
    its, vals = _rrd_series(tmp_path / "s.rrd", "/metrics/R_ave")
    assert its == [1] and vals == [[1.0]]


def test_check_reports_missing_dir(tmp_path, capsys):
    assert main([str(tmp_path / "nope")]) == 2
    assert os.path.basename(str(tmp_path / "nope")) in capsys.readouterr().err


def test_live_viewer_gone_does_not_stall_the_run(tmp_path, monkeypatch):
    """The spawn path with no viewer listening: flushes stop waiting, the file is complete."""
    import rerun as rr

    from dacorl.tracking import rerun_sink

    monkeypatch.setattr(rerun_sink, "_has_display", lambda: True)
    monkeypatch.setattr(rr, "spawn", lambda **kw: None)  # a viewer that never came up
    monkeypatch.setattr(rerun_sink, "VIEWER_PORT", 9)  # nothing listens on the discard port
    sink = RerunSink(
        tmp_path / "live.rrd", name="t", iterations_per_task=1, spawn=True, logger=None
    )
    assert sink._live
    took = []
    for i in range(1, 5):
        sink.log(
            "/test",
            {
                "global_iteration": i,
                "returns": [float(i)],
                "R_ave": float(i),
                "R_bar_ave": 1.0,
                "forgetting": None,
            },
            time.time_ns(),
        )
        t = time.perf_counter()
        sink.flush()
        took.append(time.perf_counter() - t)
    sink.close()
    assert max(took[1:]) < 0.5, took
    its, vals = _rrd_series(tmp_path / "live.rrd", "/metrics/R_ave")
    assert its == [1, 2, 3, 4] and [v[0] for v in vals] == [1.0, 2.0, 3.0, 4.0]
