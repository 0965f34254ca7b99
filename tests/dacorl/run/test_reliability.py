"""Issue 16's runner-side failures, each reproduced: two processes on one run directory, a
full disk, SIGTERM during start-up, a refused command rewriting a finished run's .hydra/,
and sinks that must each be closed whatever the others do."""

from __future__ import annotations

import errno
import json
import signal
import subprocess
import sys
import time

import pytest
from support import ROOT, TRAIN

from dacorl.tracking import Tracker
from dacorl.tracking.base import Sink
from dacorl.tracking.check import check_run

SMOKE = ["protocol=smoke", "progress=false", "tracking.rerun=false"]
TIMING = {"wall_time_s", "resumed_parts", "git", "versions"}


def results(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in TIMING}


def popen(*args):
    return subprocess.Popen(
        [sys.executable, str(TRAIN), *args],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_a_second_process_on_a_run_directory_is_refused_with_one_line(tmp_path, run_train):
    d = tmp_path / "run"
    first = popen(
        *SMOKE, "protocol.iterations_per_task=40", "protocol.eval_every=10", f"hydra.run.dir={d}"
    )
    t0 = time.time()
    while not (d / "checkpoint.pt").exists() and first.poll() is None and time.time() - t0 < 120:
        time.sleep(0.05)
    assert first.poll() is None, "the first run ended before the second started"
    for extra in ((), ("resume=true",)):
        second = run_train(*SMOKE, f"hydra.run.dir={d}", *extra, check=False)
        assert second.returncode == 2
        assert "in use by another process" in second.stderr
        assert "Traceback" not in second.stderr
    _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err[-2000:]
    assert check_run(d)[0] == 0


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    from golden_runs import compose

    from dacorl.runner import run

    return run(compose(("method=dacorl",)), tmp_path_factory.mktemp("ref") / "run")


def test_a_full_disk_ends_the_run_resumably_and_leaves_no_temporary(
    tmp_path, reference, monkeypatch
):
    from golden_runs import compose

    import dacorl.callbacks
    from dacorl.runner import StorageError, run

    real, calls = dacorl.callbacks.save_checkpoint, []

    def full_disk_at_the_third(out_dir, state):
        calls.append(1)
        if len(calls) == 3:  # the disk fills up at the third test (the write's own clean-up
            # of its temporary is the next test's subject)
            raise OSError(errno.ENOSPC, "No space left on device", str(out_dir / "x.tmp"))
        return real(out_dir, state)

    monkeypatch.setattr(dacorl.callbacks, "save_checkpoint", full_disk_at_the_third)
    d = tmp_path / "run"
    with pytest.raises(StorageError, match="No space left on device.*resume=true"):
        run(compose(("method=dacorl",)), d)
    assert (d / "checkpoint.pt").exists() and not list(d.glob("*.tmp"))
    assert not (d / "summary.json").exists()
    _, lines = check_run(d)  # every sink was closed: a complete file, no summary yet
    assert any("metrics.mcap: complete" in line for line in lines)
    assert any("summary.json: missing" in line for line in lines)
    monkeypatch.setattr(dacorl.callbacks, "save_checkpoint", real)
    resumed = run(compose(("method=dacorl", "resume=true")), d)
    assert results(resumed) == results(reference) and resumed["resumed_parts"] == 1


def test_save_checkpoint_removes_its_temporary_when_the_write_fails(tmp_path, monkeypatch):
    import builtins

    from dacorl.checkpoint import load_checkpoint, save_checkpoint

    save_checkpoint(tmp_path, {"n": 1})
    real_open = builtins.open

    class Full:
        def __init__(self, f):
            self.f = f

        def __enter__(self):
            return self

        def __exit__(self, *a):
            self.f.close()

        def write(self, b):
            self.f.write(b[:10])
            raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(
        builtins,
        "open",
        lambda p, m="r", *a, **k: (
            Full(real_open(p, m)) if str(p).endswith("checkpoint.tmp") else real_open(p, m, *a, **k)
        ),
    )
    with pytest.raises(OSError):
        save_checkpoint(tmp_path, {"n": 2})
    monkeypatch.undo()
    assert not (tmp_path / "checkpoint.tmp").exists()
    assert load_checkpoint(tmp_path) == {"n": 1}  # the last good one, untouched


def test_every_sink_is_closed_even_when_one_fails():
    closed = []

    class Bad(Sink):
        metadata = log = flush = lambda *a: None

        def close(self):
            closed.append("bad")
            raise OSError(errno.ENOSPC, "No space left on device")

    class Good(Bad):
        def close(self):
            closed.append("good")

    with pytest.raises(OSError, match="No space"):
        Tracker([Bad(), Good()]).close()
    assert closed == ["bad", "good"]


def test_sigterm_during_start_up_exits_75_not_minus_15(tmp_path):
    d = tmp_path / "run"
    proc = popen(*SMOKE, "method=cdkd", f"hydra.run.dir={d}")
    t0 = time.time()
    while not (d / "train.log").exists() and proc.poll() is None and time.time() - t0 < 120:
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 75, err[-2000:]
    assert "Interrupted, resumable" in err and "Traceback" not in err


def test_sigterm_before_the_run_starts_is_honoured_at_start_up(tmp_path):
    from golden_runs import compose

    from dacorl import signals
    from dacorl.runner import Interrupted, run

    signals._requested.append("SIGTERM")  # as the entry point's handler records it
    try:
        with pytest.raises(Interrupted, match="during start-up"):
            run(compose(("method=naive",)), tmp_path / "run")
    finally:
        signals.clear()
    assert not (tmp_path / "run" / "checkpoint.pt").exists()
    assert signals.requested() is None


def test_refused_and_skipped_commands_leave_a_finished_runs_hydra_files(tmp_path, run_train):
    d = tmp_path / "run"
    run_train(*SMOKE, "method=naive", f"hydra.run.dir={d}")
    files = {p.name: p.read_bytes() for p in (d / ".hydra").iterdir()}
    assert set(files) == {"config.yaml", "hydra.yaml", "overrides.yaml"}
    summary = (d / "summary.json").read_bytes()
    for extra in ((), ("resume=true",), ("resume=true", "seed=3"), ("eval.episodes=0",)):
        run_train(*SMOKE, "method=naive", f"hydra.run.dir={d}", *extra, check=False)
        assert {p.name: p.read_bytes() for p in (d / ".hydra").iterdir()} == files, extra
        assert (d / "summary.json").read_bytes() == summary
    assert json.loads(summary)["method"] == "naive"


@pytest.mark.parametrize("text", ["[1, 2]", "{not json", '"a string"'])
def test_check_reports_a_summary_that_is_no_object_as_broken(tmp_path, text):
    from dacorl.tracking.check import BROKEN

    (tmp_path / "summary.json").write_text(text)
    status, lines = check_run(tmp_path)
    assert status == BROKEN and any("summary.json: unreadable" in line for line in lines)
