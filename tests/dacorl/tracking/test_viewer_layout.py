"""run.rrd as the viewer shows it, read back from the file: the saved layout, the contexts'
names and colours, the heatmaps, the behaviour view, and a finished file's size."""

from __future__ import annotations

import subprocess
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from bench.logging_cost import quick_run_records
from dacorl.tracking.rerun_blueprint import read_blueprint
from dacorl.tracking.rerun_sink import RerunSink, rerun_cli
from dacorl.tracking.rerun_style import context_colour
from dacorl.tracking.rrd_compact import compact_rrd

MAX_QUICK_RRD = 2_000_000  # bytes: a quick navigation run's run.rrd (issue 19)


def _write(path: Path, *, num_tasks=6, ipt=10, eval_every=5, nav_type=None, compact=True, extra=()):
    sink = RerunSink(
        path,
        name="t",
        iterations_per_task=ipt,
        logger=None,
        num_tasks=num_tasks,
        eval_every=eval_every,
        nav_type=nav_type,
        compact=compact,
    )
    records = list(
        quick_run_records(num_tasks=num_tasks, iterations_per_task=ipt, eval_every=eval_every)
    )
    for topic, rec in [*records[:-1], *extra, records[-1]]:
        if topic is None:
            sink.flush()
        else:
            sink.log(topic, rec, time.time_ns())
    sink.close()
    return records


def _chunks(path: Path) -> dict[str, list]:
    """entity -> [(component columns as python values), ...] of the recording."""
    from rerun.chunk import RrdReader

    out: dict[str, list] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for c in RrdReader(path).stream():
            rb = c.to_record_batch()
            out.setdefault(c.entity_path, []).append(
                {n: rb.column(n).to_pylist() for n in rb.schema.names}
            )
    return out


def _latest(chunks: list[dict], column: str):
    vals = [v for c in chunks if column in c for v in c[column] if v is not None]
    return vals[-1] if vals else None


def _image(chunks: list[dict], kind: str) -> np.ndarray:
    fmt = _latest(chunks, f"{kind}:format")
    fmt = fmt[0] if isinstance(fmt, list) else fmt
    buf = _latest(chunks, f"{kind}:buffer")
    buf = bytes(buf[0] if isinstance(buf[0], list) else buf)
    dtype = {"DepthImage": np.float16, "SegmentationImage": np.uint8}[kind]
    return np.frombuffer(buf, dtype=dtype).reshape(fmt["height"], fmt["width"])


@pytest.fixture(scope="module")
def small_run(tmp_path_factory) -> tuple[Path, list]:
    path = tmp_path_factory.mktemp("layout") / "run.rrd"
    return path, _write(path, nav_type=1)


def test_layout_answers_the_runs_questions(small_run):
    bp = read_blueprint(small_run[0])
    views = {v["name"]: v for v in bp["views"].values()}
    # opens at the end and follows a live run
    assert bp["panels"]["time_panel"]["TimePanelBlueprint:play_state"] == 3  # Following
    # every time series shows the whole run, not a window around the cursor
    series = [v for v in views.values() if v["cls"] == "TimeSeries"]
    assert len(series) >= 9
    for v in series:
        assert v.get("TimeAxis:view_range") == {"start": None, "end": None}, v["name"]
    # one quantity scale per plot
    assert views["RL loss"]["contents"] == ["/train/loss/rl", "/train/loss/total"]
    assert views["Distillation and EWC losses"]["contents"] == [
        "/train/loss/**",
        "- /train/loss/rl",
        "- /train/loss/total",
    ]
    assert views["Gradient norm (before clipping)"]["origin"] == "/train/grad_norm"
    assert views["K_t: contexts so far"]["origin"] == "/context/K"
    assert views["ARI so far (assigned vs true contexts)"]["origin"] == "/context/ari"
    shown = [q for v in views.values() for q in v.get("contents", []) + [v["origin"]]]
    for gone in ("/context/period", "/context/assigned", "/context/true", "/test/per_task"):
        assert not any(q.startswith(gone) for q in shown), gone
    # heatmaps instead of per-task lines; the posterior and map as 2-D views
    for name in (
        "Test return: tasks (rows) x tests (columns)",
        "Head used: tasks x tests (colour: context)",
        "Transfer R_i(j): task i x period j",
        "Context posterior at the period start",
        "Legend",
        "Behaviour: the period's task and its test episodes",
    ):
        assert views[name]["cls"] == "2D", name
    # Summary first among the tabs, and the one shown
    tabs = [c for c in bp["containers"].values() if c["kind"] == "Tabs"]
    text_tabs = next(t for t in tabs if len(t["contents"]) == 4)
    first = text_tabs["contents"][0].split("/")[-1]
    assert bp["views"][first]["name"] == "Summary"
    assert text_tabs["active_tab"] == text_tabs["contents"][0]
    assert bp["order"][0] == "Test return: R_ave, R-bar_ave so far"


def test_contexts_named_and_coloured_once(small_run):
    ch = _chunks(small_run[0])
    ctx = _latest(ch["/"], "AnnotationContext:context")[0]
    by_id = {d["class_id"]: d["class_description"]["info"] for d in ctx}
    for k in range(4):
        assert by_id[k]["label"] == f"c{k}"
        rgba = by_id[k]["color"]
        assert ((rgba >> 24) & 255, (rgba >> 16) & 255, (rgba >> 8) & 255) == context_colour(k)
    # the map, the legend and the heads heatmap use the class ids, not colours of their own
    assert _latest(ch["/context/map/tasks"], "Points2D:class_ids") is not None
    legend = _latest(ch["/context/legend"], "Points2D:labels")
    assert legend[0].startswith("c0: ") and "true" in legend[0]
    # posterior: labelled bars, the last one the option of a new context
    labels = _latest(ch["/context/posterior/labels"], "Points2D:labels")
    assert labels[0].startswith("c0") and labels[-1].startswith("new")
    assert sum("(chosen)" in s for s in labels) == 1


def test_a_one_hot_posterior_has_no_new_bar(tmp_path):
    """Oracle and CDKD log a one-hot over the existing contexts (posterior_new false): every
    bar is a context, the last one too."""
    hot = {"period": 5, "context": 2, "new_context": False, "num_contexts": 3,
           "posterior": [0.0, 0.0, 1.0], "posterior_new": False, "counts": [2, 2, 2]}  # fmt: skip
    _write(tmp_path / "run.rrd", extra=[("/period", hot)])
    labels = _latest(_chunks(tmp_path / "run.rrd")["/context/posterior/labels"], "Points2D:labels")
    assert labels == ["c0", "c1", "c2: 1.00 (chosen)"]


def test_heatmaps_hold_every_test(small_run):
    path, records = small_run
    tests = [r for t, r in records if t == "/test"]
    ch = _chunks(path)
    ret = _image(ch["/test/heatmap/returns"], "DepthImage")
    want = np.stack([np.asarray(t["returns"], float) for t in tests], axis=1)
    np.testing.assert_allclose(ret, want, rtol=2e-3, atol=2e-2)  # float16
    heads = _image(ch["/test/heatmap/heads"], "SegmentationImage")
    assert (heads == np.stack([t["policy_keys"] for t in tests], axis=1)).all()
    # a period per unit of x: as wide as the transfer matrix
    assert _latest(ch["/test/heatmap/returns"], "Transform3D:scale")[0][0] == pytest.approx(0.5)
    transfer = _image(ch["/test/transfer/matrix"], "DepthImage")
    last = [t for t in tests if t["iteration"] == 10]
    np.testing.assert_allclose(
        transfer, np.stack([t["returns"] for t in last], axis=1), rtol=2e-3, atol=2e-2
    )


def test_behaviour_view_draws_task_and_paths(tmp_path):
    """Type III: goal and puddles from the period's task parameters; the test episodes'
    paths from an /episodes record, coloured by head."""
    sink = RerunSink(
        tmp_path / "b.rrd",
        name="t",
        iterations_per_task=2,
        logger=None,
        nav_type=3,
        map_space="feature",
    )
    params = [0.3, 0.3, -0.3, 0.2, 0.1, -0.4, 0.4, -0.1]
    sink.log(
        "/period",
        {
            "period": 0,
            "context": 0,
            "true_context": 0,
            "new_context": True,
            "num_contexts": 1,
            "task_params": params,
        },
        time.time_ns(),
    )
    paths = [[[0, 0], [0.1, -0.05], [0.2, -0.1]], [[0, 0], [0.05, 0.1]]]
    sink.log(
        "/episodes",
        {
            "global_iteration": 2,
            "period": 0,
            "policy_keys": [0, 0],
            "returns": [-1.5, -2.0],
            "paths": paths,
        },
        time.time_ns(),
    )
    sink.close()
    ch = _chunks(tmp_path / "b.rrd")
    assert _latest(ch["/behaviour/goal"], "Points2D:positions")[0] == pytest.approx([0.4, 0.1])
    assert len(_latest(ch["/behaviour/puddles"], "Points2D:positions")) == 3
    assert _latest(ch["/behaviour/puddles"], "Points2D:radii") == pytest.approx([0.1, 0.15, 0.2])
    strips = _latest(ch["/behaviour/paths"], "LineStrips2D:strips")
    assert len(strips) == 2 and strips[0][-1] == pytest.approx([0.2, 0.1])
    assert _latest(ch["/behaviour/paths"], "LineStrips2D:class_ids") == [0, 0]


def test_quick_run_file_small_verified_and_compacted(tmp_path):
    """The records of a protocol=quick navigation run (50 tasks, 5,000 iterations, 500
    tests, a flush after each): the finished file is compacted to at most 2 MB."""
    path = tmp_path / "run.rrd"
    _write(path, num_tasks=50, ipt=100, eval_every=10, nav_type=1)
    size = path.stat().st_size
    assert size <= MAX_QUICK_RRD, size
    assert not list(tmp_path.glob("*.optimizing"))
    p = subprocess.run(
        [rerun_cli(), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120
    )
    assert p.returncode == 0, p.stdout + p.stderr
    from rerun.chunk import RrdReader

    assert sum(1 for _ in RrdReader(path).stream()) < 400  # a few chunks per entity
    assert read_blueprint(path)["order"]  # the layout survived the compaction


def test_compaction_failure_leaves_file(tmp_path, monkeypatch):
    from dacorl.tracking import rrd_compact

    path = tmp_path / "r.rrd"
    _write(path, compact=False)
    data = path.read_bytes()
    monkeypatch.setattr(rrd_compact, "rerun_cli", lambda: "/bin/false")
    done, why = compact_rrd(path)
    assert not done and "left as written" in why
    assert path.read_bytes() == data and not list(tmp_path.glob("*.optimizing"))


def test_period_episodes_record(tmp_path):
    """The /episodes record the loop would emit at a period's end (navigation Type III): the
    paths start at the start, move at most 0.1 per axis a step, and drawing them leaves the
    method's own generator untouched."""
    from types import SimpleNamespace

    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from dacorl.build import build_method, build_setup
    from dacorl.config import register_configs
    from dacorl.loop import LoopSettings
    from dacorl.tracking.episodes import period_episodes

    register_configs()
    GlobalHydra.instance().clear()
    conf = Path(__file__).resolve().parents[3] / "conf"
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        cfg = compose("config", overrides=["protocol=smoke", "env=navigation_type3"])
    GlobalHydra.instance().clear()
    setup = build_setup(cfg)
    method = build_method(cfg, setup)
    loop = SimpleNamespace(setup=setup, method=method, s=LoopSettings.from_config(cfg))
    state = method.rng.bit_generator.state
    test = {"global_iteration": 4, "period": 0, "policy_keys": [0] * setup.tasks.num_tasks}
    rec = period_episodes(loop, test, np.random.default_rng(0), episodes=2)
    assert method.rng.bit_generator.state == state
    assert len(rec["paths"]) == 2 and len(rec["returns"]) == 2
    for path in rec["paths"]:
        p = np.asarray(path)
        assert p.shape[1] == 2 and 2 <= len(p) <= setup.family.horizon + 1
        assert p[0] == pytest.approx(setup.family.start)
        assert np.abs(np.diff(p, axis=0)).max() <= 0.1 + 1e-9
    assert len(rec["puddles"]) == 3 and len(rec["goal"]) == 2
    # the sink draws it
    sink = RerunSink(
        tmp_path / "e.rrd",
        name="t",
        iterations_per_task=4,
        logger=None,
        nav_type=3,
        map_space="feature",
    )
    sink.log("/episodes", rec, time.time_ns())
    sink.close()
    ch = _chunks(tmp_path / "e.rrd")
    assert len(_latest(ch["/behaviour/paths"], "LineStrips2D:strips")) == 2


def test_compacting_finished_runs_afterwards_leaves_running_ones_alone(tmp_path, capsys):
    """`python -m dacorl.tracking.rrd_compact <tree>`: the recordings of runs written before
    the sink compacted on close shrink; a run without a summary, or one whose directory is
    locked by a live process, is skipped with one line."""
    from dacorl.runlock import RunLock
    from dacorl.tracking.rrd_compact import compact_finished

    dirs = {n: tmp_path / n for n in ("done", "going", "locked")}
    for d in dirs.values():
        d.mkdir()
        _write(d / "run.rrd", num_tasks=12, compact=False)
    (dirs["done"] / "summary.json").write_text("{}")
    (dirs["locked"] / "summary.json").write_text("{}")
    before = {n: (d / "run.rrd").read_bytes() for n, d in dirs.items()}
    with RunLock(dirs["locked"]):
        assert compact_finished([tmp_path]) == 0
    out = capsys.readouterr().out
    assert f"skipped: {dirs['going'] / 'run.rrd'}: the run has not finished" in out
    assert f"skipped: {dirs['locked'] / 'run.rrd'}: its run directory is in use" in out
    for n in ("going", "locked"):
        assert (dirs[n] / "run.rrd").read_bytes() == before[n]
    after = dirs["done"] / "run.rrd"
    assert after.stat().st_size < len(before["done"]) and "compacted" in out
    assert read_blueprint(after)["order"]  # still a recording the viewer opens with its layout
