import json
import os
import signal
import subprocess
import sys
import time

import pytest
from support import ROOT, TRAIN

from dacorl.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from dacorl.tracking import read_run
from dacorl.tracking.check import check_run

ARGS = [
    "protocol=smoke",
    "tasks.num_tasks=3",
    "protocol.iterations_per_task=20",
    "protocol.eval_every=5",
    "eval.generalization_episodes=2",
]
TIMING = {"wall_time_s", "resumed_parts"}


def start(run_dir, *extra):
    return subprocess.Popen(
        [sys.executable, str(TRAIN), *ARGS, f"hydra.run.dir={run_dir}", *extra],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def wait_for_tests(run_dir, n, proc, timeout=120):
    """Block until the run's checkpoint holds at least n tests."""
    t0 = time.time()
    while time.time() - t0 < timeout:
        ck = run_dir / "checkpoint.pt"
        if ck.exists():
            try:
                if load_checkpoint(run_dir)["run"]["n_tests"] >= n:
                    return
            except (CheckpointError, OSError, EOFError):
                pass
        if proc.poll() is not None:
            raise AssertionError("run ended before the kill: " + proc.stderr.read()[-2000:])
        time.sleep(0.05)
    raise AssertionError("timed out waiting for tests")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    from support import train

    d = tmp_path_factory.mktemp("ref") / "run"
    train(*ARGS, f"hydra.run.dir={d}")
    return json.loads((d / "summary.json").read_text())


def same_apart_from_timings(a, b):
    assert {k for k in a if a[k] != b.get(k)} <= TIMING
    assert set(a) == set(b)


def test_sigkill_after_the_second_test_then_resume_is_identical(tmp_path, reference, run_train):
    d = tmp_path / "run"
    proc = start(d)
    wait_for_tests(d, 2, proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (d / "summary.json").exists()
    run_train(*ARGS, f"hydra.run.dir={d}", "resume=true")
    s = json.loads((d / "summary.json").read_text())
    same_apart_from_timings(reference, s)
    assert s["resumed_parts"] == 1
    topics, _ = read_run(d)  # the parts join into one history without duplicates
    assert [r["R_ave"] for r in topics["/test"]] == reference["R_ave"]
    assert [r["global_iteration"] for r in topics["/train"]] == list(range(1, 61))
    assert (d / "metrics.part1.mcap").exists()
    status, lines = check_run(d)  # the killed first part is superseded: the run is complete
    assert status == 0 and any("superseded" in line for line in lines)
    # the analysis reads the joined history too: its metrics are the summary's
    from analysis.load import load_runs

    row = load_runs(d).runs.iloc[0]
    assert row["iterations_done"] == 60 and not row["partial"]
    assert row["R_bar_ave"] == pytest.approx(s["R_bar_ave"], rel=1e-12)
    assert row["forgetting"] == pytest.approx(s["forgetting"], rel=1e-12)


def test_sigterm_checkpoints_and_exits_resumable(tmp_path, reference, run_train):
    d = tmp_path / "run"
    proc = start(d)
    wait_for_tests(d, 1, proc)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 75
    assert "resumable" in err and "resume=true" in err
    run_train(*ARGS, f"hydra.run.dir={d}", "resume=true")
    same_apart_from_timings(reference, json.loads((d / "summary.json").read_text()))


def test_corrupt_checkpoint_falls_back_to_the_previous_one(tmp_path):
    save_checkpoint(tmp_path, {"n": 1})
    save_checkpoint(tmp_path, {"n": 2})
    assert load_checkpoint(tmp_path)["n"] == 2
    latest = tmp_path / "checkpoint.pt"
    data = bytearray(latest.read_bytes())
    data[-5] ^= 0xFF  # flip one byte of the payload
    latest.write_bytes(bytes(data))
    assert load_checkpoint(tmp_path)["n"] == 1
    prev = tmp_path / "checkpoint.prev.pt"
    prev.write_bytes(prev.read_bytes()[:20])  # truncated
    with pytest.raises(CheckpointError, match="corrupt"):
        load_checkpoint(tmp_path)


def test_no_checkpoint_means_a_fresh_start(tmp_path):
    assert load_checkpoint(tmp_path) is None
    os.makedirs(tmp_path / "x")
    assert load_checkpoint(tmp_path / "x") is None


@pytest.mark.parametrize(
    "change,key",
    [
        ("method=naive", "method.name"),
        ("context.alpha=5", "context.alpha"),
        ("seed=7", "seed"),
        ("tasks.num_tasks=2", "tasks.num_tasks"),
    ],
)
def test_resume_with_another_config_is_refused_naming_the_keys(tmp_path, run_train, change, key):
    d = tmp_path / "run"
    proc = start(d)
    wait_for_tests(d, 1, proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    before = sorted((p.name, p.stat().st_size) for p in d.iterdir())
    out = run_train(*ARGS, f"hydra.run.dir={d}", "resume=true", change, check=False)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    line = next(x for x in out.stderr.splitlines() if x.startswith("Error:"))
    assert "differs from the run" in line and key in line
    # nothing of the interrupted run changed but Hydra's own files and the lock, which holds
    # the pid of its last holder (the refused process took it: one more digit, one more byte)
    after = sorted((p.name, p.stat().st_size) for p in d.iterdir())
    ours = (".hydra", "train.log", ".lock")
    assert [x for x in after if x[0] not in ours] == [x for x in before if x[0] not in ours]
    assert (d / ".lock").is_file()


def test_a_fresh_start_drops_part_files_of_an_earlier_attempt(tmp_path, reference, run_train):
    """Both checkpoints gone (deleted as the error message advises): the fresh start's record
    must not be joined with the earlier attempt's parts."""
    d = tmp_path / "run"
    proc = start(d)
    wait_for_tests(d, 1, proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    run_train(*ARGS, f"hydra.run.dir={d}", "resume=true")  # completes as part 1
    (d / "summary.json").unlink()
    (d / "metrics.part1.mcap").rename(d / "metrics.part2.mcap")  # a stale later part
    run_train(*ARGS, f"hydra.run.dir={d}", "resume=true")  # no checkpoint: afresh
    s = json.loads((d / "summary.json").read_text())
    assert not (d / "metrics.part2.mcap").exists() and s["resumed_parts"] == 0
    topics, _ = read_run(d)
    assert [r["R_ave"] for r in topics["/test"]] == reference["R_ave"]


def test_all_checkpoints_corrupt_is_one_line_not_a_traceback(tmp_path, run_train):
    d = tmp_path / "run"
    d.mkdir()
    for name in ("checkpoint.pt", "checkpoint.prev.pt"):
        (d / name).write_bytes(b"0" * 64 + b"\nnot a checkpoint")
    out = run_train(*ARGS, f"hydra.run.dir={d}", "resume=true", check=False)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "no usable checkpoint" in out.stderr and "corrupt" in out.stderr


class _Planted:
    """A pickle that, loaded without weights_only, runs code (here: creates a marker file)."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (exec, (f"open({self.marker!r}, 'w').write('ran')",))


def plant(path, marker) -> None:
    """A checkpoint file with a valid checksum around a code-running pickle."""
    import hashlib
    import pickle

    payload = pickle.dumps(
        {
            "format": "dacorl-run-state",
            "version": 2,  # protocol 2: torch's
            "state": {"run": _Planted(marker)},
        },
        protocol=2,
    )
    path.write_bytes(hashlib.sha256(payload).hexdigest().encode() + b"\n" + payload)


def test_a_planted_pickle_is_refused_and_runs_no_code(tmp_path):
    marker = tmp_path / "ran"
    plant(tmp_path / "checkpoint.pt", marker)
    with pytest.raises(CheckpointError, match="refused: it holds pickled objects"):
        load_checkpoint(tmp_path)
    assert not marker.exists()


def test_a_checkpoint_holds_plain_data_only(tmp_path):
    import numpy as np

    from dacorl.state import from_plain, to_plain

    state = {"g": np.random.default_rng([3, 1]), "a": np.arange(3.0), "d": {5: (1, None)}}
    save_checkpoint(tmp_path, {"run": to_plain(state)})
    back = from_plain(load_checkpoint(tmp_path)["run"])
    assert back["g"].random() == np.random.default_rng([3, 1]).random()
    assert back["a"].dtype == np.float64 and back["d"] == {5: (1, None)}
    with pytest.raises(TypeError, match="not plain state"):
        to_plain({"x": object()})


def test_resume_refuses_a_planted_checkpoint_with_one_line_and_runs_no_code(tmp_path, run_train):
    d = tmp_path / "run"
    proc = start(d)
    wait_for_tests(d, 1, proc)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)
    assert proc.returncode == 75
    marker = tmp_path / "ran"
    for name in ("checkpoint.pt", "checkpoint.prev.pt"):
        plant(d / name, marker)
    res = run_train(*ARGS, f"hydra.run.dir={d}", "resume=true", check=False)
    assert res.returncode != 0 and not marker.exists()
    last = res.stderr.strip().splitlines()[-1]
    assert "refused: it holds pickled objects" in last and "Traceback" not in res.stderr
    from analysis.status import _progress

    assert "refused" in _progress(d, 20) and not marker.exists()


# -- the record covers the checkpoint ------------------------------------------------------------
def test_every_checkpoint_is_written_after_the_record_on_disk_covers_it(tmp_path, monkeypatch):
    """The kill that CI once caught: a checkpoint saved before the MCAP's flush, and a SIGKILL
    between the two, resume past records the file never got (a hole in the joined history)."""
    import dacorl.callbacks as callbacks
    from dacorl.config import compose_config
    from dacorl.runner import run
    from dacorl.tracking.reader import recover_mcap

    seen = []
    real = callbacks.save_checkpoint

    def checked(out_dir, state):
        on_disk = recover_mcap(out_dir / "metrics.mcap").topics.get("/test", [])
        seen.append((len(on_disk), state["run"]["n_tests"]))
        return real(out_dir, state)

    monkeypatch.setattr(callbacks, "save_checkpoint", checked)
    run(compose_config([*ARGS, "tracking.rerun=false", "progress=false"]), tmp_path / "run")
    assert len(seen) >= 12 and seen[-1][1] == 12  # 3 tasks x 4 tests, and the stop's
    assert all(on_disk >= n for on_disk, n in seen), seen


def _parts(d, resume_counts: int) -> None:
    """Two parts of a run: the first holds one test, the second resumed from a checkpoint
    that had counted ``resume_counts`` tests."""
    from dacorl.tracking.mcap_sink import McapSink

    d.mkdir()
    first = McapSink(d / "metrics.mcap")
    first.log("/test", {"global_iteration": 5, "R_ave": -3.0}, 1)
    first.close()
    second = McapSink(d / "metrics.part1.mcap")
    second.metadata("resume", {"part": "1", "counts": json.dumps({"/test": resume_counts})})
    second.log("/test", {"global_iteration": 10 * resume_counts, "R_ave": -2.0}, 2)
    second.close()


def test_parts_that_leave_a_hole_are_broken_not_joined(tmp_path, caplog):
    from analysis.record import BrokenRun, parse_run

    hole, whole = tmp_path / "hole", tmp_path / "whole"
    _parts(hole, 2)  # the checkpoint had counted a second test that the first file lost
    _parts(whole, 1)
    status, lines = check_run(hole)
    assert status == 2
    assert any(
        "metrics.part1.mcap: the parts do not join" in x and "1 of /test" in x for x in lines
    )
    status, lines = check_run(whole)  # no summary: truncated, not broken
    assert status == 1 and not any("do not join" in x for x in lines)
    with pytest.raises(BrokenRun, match="1 of /test"):
        parse_run(hole, "hole")
    caplog.clear()
    topics, _ = read_run(hole)  # a reader still gets what there is, and a warning
    assert [r["R_ave"] for r in topics["/test"]] == [-3.0, -2.0]
    assert "do not join" in caplog.text
    caplog.clear()
    topics, _ = read_run(whole)
    assert [r["R_ave"] for r in topics["/test"]] == [
        -3.0,
        -2.0,
    ] and "do not join" not in caplog.text
