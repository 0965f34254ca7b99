"""What the real-cluster tests share: the run configs, the cluster's address, reading run
directories and comparing summaries, watching SLURM's queue. The clusters themselves are
brought up and stopped by the scripts beside this file (``tests/cluster/run_scale.sh``)."""

from __future__ import annotations

import atexit
import json
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TRAIN = ROOT / "launch" / "train.py"

# The same small navigation run everywhere: smoke protocol, one evaluation episode, no rerun.
BASE = [
    "protocol=smoke",
    "eval.episodes=1",
    "eval.generalization_episodes=1",
    "tracking.rerun=false",
    "progress=false",
]
# (a), (d): a few iterations per job
TINY = [*BASE, "tasks.num_tasks=2", "protocol.iterations_per_task=2", "protocol.eval_every=2"]
# (b), Ray: long enough to be interrupted after its first period (a checkpoint every 10
# iterations) with two periods still to go; about 15-30 s on one core
MEDIUM = [*BASE, "tasks.num_tasks=3", "protocol.iterations_per_task=100", "protocol.eval_every=10"]
MEDIUM_ITERATIONS = 300
# keys that may differ between a resumed run and an uninterrupted one
VOLATILE = {"wall_time_s", "resumed_parts", "git", "versions"}
RESUMED = re.compile(
    r"resuming from the checkpoint at period (\d+), iteration (\d+) \(part (\d+)\)"
)


def slurm_partition() -> str | None:
    """The test partition, when the test SLURM cluster is up (run_scale.sh exports it)."""
    part = os.environ.get("DACORL_SLURM_PARTITION")
    if not part or not os.environ.get("SLURM_CONF"):
        return None
    ok = subprocess.run(["sinfo", "-h", "-p", part, "-o", "%T"], capture_output=True, text=True)
    return part if ok.returncode == 0 and ok.stdout.strip() else None


def ray_address() -> str | None:
    return os.environ.get("DACORL_RAY_ADDRESS") or None


_started: list[subprocess.Popen] = []


@atexit.register
def _kill_leftovers() -> None:
    """A sweep's launcher ignores SIGTERM and SIGINT (launch/train.py turns them into a stop
    request that only a run acts on): if the tests end early (Ctrl-C, a failure), kill what they
    started, so that no launcher is left waiting for its jobs."""
    for proc in _started:
        if proc.poll() is None:
            proc.kill()


def start_train(*overrides: str, log: Path) -> subprocess.Popen:
    """launch/train.py in the background (as a user would), its output into ``log``."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    out = open(log, "w")  # noqa: SIM115 (closed by finish())
    proc = subprocess.Popen(
        [sys.executable, str(TRAIN), *overrides],
        cwd=ROOT,
        env=env,
        stdout=out,
        stderr=subprocess.STDOUT,
        text=True,
    )
    proc.log_path = log
    proc.log_file = out
    _started.append(proc)
    return proc


def finish(proc: subprocess.Popen, timeout: float, slurm_sweep: Path | None = None) -> str:
    """Wait for ``proc``; its output; fails (with the output's tail) unless it exited 0.

    With ``slurm_sweep``, fails as soon as SLURM reports one of the sweep's jobs failed: there
    is no accounting database here (sacct), so submitit learns of a job only from its result
    file, which a job that died never writes, and would wait for ever."""
    end = time.monotonic() + timeout
    try:
        while proc.poll() is None:
            if time.monotonic() > end:
                raise AssertionError(f"timed out after {timeout} s:\n{tail(proc.log_path)}")
            if slurm_sweep is not None and (failed := failed_jobs(slurm_sweep)):
                raise AssertionError(
                    f"SLURM jobs failed: {failed}\n{submitit_logs(slurm_sweep)[-4000:]}"
                )
            time.sleep(1)
    except AssertionError:
        proc.kill()
        proc.wait()
        raise
    finally:
        proc.log_file.close()
    text = Path(proc.log_path).read_text()
    assert proc.returncode == 0, f"exit {proc.returncode}:\n{text[-4000:]}"
    return text


def failed_jobs(sweep: Path) -> list[str]:
    """The sweep's SLURM jobs that ended other than COMPLETED."""
    if not (sweep / ".submitit").is_dir():
        return []
    bad = []
    for job in sweep_job_ids(sweep):
        out = subprocess.run(
            ["scontrol", "-o", "show", "job", job], capture_output=True, text=True
        ).stdout
        state = re.search(r"JobState=(\S+)", out)
        if state and state.group(1) in {
            "FAILED",
            "CANCELLED",
            "TIMEOUT",
            "NODE_FAIL",
            "OUT_OF_MEMORY",
            "BOOT_FAIL",
            "DEADLINE",
        }:
            bad.append(f"{job} {state.group(1)}")
    return bad


def tail(path: Path, n: int = 4000) -> str:
    try:
        return Path(path).read_text()[-n:]
    except OSError:
        return ""


def summary(run_dir: Path) -> dict:
    return json.loads((Path(run_dir) / "summary.json").read_text())


def assert_same_result(got: dict, want: dict) -> None:
    """Equal summaries, apart from timings, resume counts and provenance."""
    g = {k: v for k, v in got.items() if k not in VOLATILE}
    w = {k: v for k, v in want.items() if k not in VOLATILE}
    assert g.keys() == w.keys()
    differ = [k for k in g if g[k] != w[k]]
    assert not differ, f"summary differs from the uninterrupted run's in {differ}"


def resumes(run_dir: Path) -> list[tuple[int, int, int]]:
    """(period, iteration, part) of each resume that train.log reports."""
    text = (Path(run_dir) / "train.log").read_text()
    return [tuple(int(x) for x in m.groups()) for m in RESUMED.finditer(text)]


def wait_for(predicate, timeout: float, what: str, poll: float = 0.2, proc=None):
    """Poll ``predicate`` until it returns something truthy; fails after ``timeout``."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the sweep ended before {what}:\n{tail(proc.log_path)}")
        time.sleep(poll)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def sh(*cmd: str) -> str:
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def slurm_jobs(job: str) -> list[dict]:
    """Slurm's records of a job (of each array task), as ``scontrol -o show job`` gives them
    (MinJobAge keeps finished jobs for 10 minutes: there is no accounting database here)."""
    out = sh("scontrol", "-o", "show", "job", job)
    return [
        dict(kv.split("=", 1) for kv in line.split() if "=" in kv)
        for line in out.splitlines()
        if line.strip()
    ]


def slurm_final(job: str, timeout: float = 120) -> list[dict]:
    """Slurm's records of ``job`` once every one has ended (a job's result file is written
    a moment before the job itself ends)."""

    def ended():
        records = slurm_jobs(job)
        live = {"PENDING", "RUNNING", "COMPLETING", "REQUEUED", "CONFIGURING", "SUSPENDED"}
        return records if all(r["JobState"] not in live for r in records) else None

    return wait_for(ended, timeout, f"SLURM job {job} to end", poll=0.5)


def sweep_job_ids(sweep: Path) -> list[str]:
    """The SLURM job ids of a submitit sweep, from its job folders: ``<array>_<task>`` for
    the tasks of an array (a sweep of several jobs), ``<job>`` for a sweep of one job."""
    return sorted(
        p.name
        for p in (sweep / ".submitit").iterdir()
        if re.fullmatch(r"\d+(_\d+)?", p.name) and (p / f"{p.name}_submitted.pkl").exists()
    )


def submitit_logs(sweep: Path) -> str:
    """Everything submitit logged in the sweep's jobs (stdout and stderr, every attempt:
    submitit opens them in append mode)."""
    return "".join(p.read_text() for p in sorted((sweep / ".submitit").rglob("*_log.*")))


class QueueWatch(threading.Thread):
    """Watches SLURM's queue while a test runs: the most jobs ever running at once in the
    partition, and (``release=True``) releases every requeued job soon after it is pending.
    Slurm holds a requeued job for about two minutes (Reason=BeginTime) before it may start
    again; on a real cluster that is harmless, here it would only slow the tests down, so the
    watcher sets its start time to now (``scontrol update JobId=... StartTime=now``) once the
    job has been pending for ``settle_s``: the hold is there to let the killed attempt's
    processes end (released at once, the new attempt can fail to start on the node)."""

    def __init__(
        self, partition: str, release: bool = False, period: float = 0.25, settle_s: float = 10.0
    ):
        super().__init__(daemon=True)
        self.partition, self.release, self.period = partition, release, period
        self.settle_s = settle_s
        self._held_since: dict[str, float] = {}
        self.max_running = 0
        self.running_seen: set[str] = set()
        self.released: list[str] = []
        self._stop_event = threading.Event()

    def run(self) -> None:
        while not self._stop_event.is_set():
            out = subprocess.run(
                ["squeue", "-h", "-r", "-p", self.partition, "-o", "%i %T %r"],
                capture_output=True,
                text=True,
            ).stdout
            rows = [line.split() for line in out.splitlines() if line.strip()]
            running = [r[0] for r in rows if r[1] == "RUNNING"]
            self.max_running = max(self.max_running, len(running))
            self.running_seen.update(running)
            if self.release:
                held = {r[0] for r in rows if len(r) >= 3 and r[1:3] == ["PENDING", "BeginTime"]}
                now = time.monotonic()
                self._held_since = {j: self._held_since.get(j, now) for j in held}
                for job, since in self._held_since.items():
                    if now - since >= self.settle_s:
                        subprocess.run(
                            ["scontrol", "update", f"JobId={job}", "StartTime=now"],
                            capture_output=True,
                        )
                        self.released.append(job)
            self._stop_event.wait(self.period)

    def __enter__(self) -> QueueWatch:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop_event.set()
        self.join(timeout=10)


def overlap_max(intervals: list[tuple[float, float]]) -> int:
    """The most half-open intervals [start, end) that hold at one instant."""
    events = sorted([(s, 1) for s, _ in intervals] + [(e, -1) for _, e in intervals])
    most = now = 0
    for _, step in events:  # at equal times an end (-1) sorts before a start (+1)
        now += step
        most = max(most, now)
    return most


def open_files_under(pid: int, folder: Path) -> bool:
    """Whether process ``pid`` holds a file under ``folder`` open."""
    folder = str(Path(folder).resolve())
    try:
        fds = os.listdir(f"/proc/{pid}/fd")
    except OSError:
        return False
    for fd in fds:
        try:
            if os.readlink(f"/proc/{pid}/fd/{fd}").startswith(folder + os.sep):
                return True
        except OSError:
            continue
    return False


def session_members(sid: int) -> list[int]:
    """The processes of session ``sid`` (the test Ray cluster's: ray_up.sh starts it with
    setsid, so every Ray process, workers included, is in it)."""
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            fields = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[3]) == sid:  # state ppid pgrp session ...
            pids.append(int(entry))
    return pids
