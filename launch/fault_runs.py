"""The smoke runs that launch/faults.py breaks: starting, waiting for, killing and reading them,
and the unbroken reference run every summary is compared with."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TRAIN = ROOT / "launch" / "train.py"
ARGS = [
    "protocol=smoke",
    "progress=false",
    "tasks.num_tasks=4",
    "protocol.iterations_per_task=20",
    "protocol.eval_every=5",
]
NOT_RESULTS = {"wall_time_s", "resumed_parts", "git", "versions"}


def train(run_dir: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(TRAIN), *ARGS, f"hydra.run.dir={run_dir}", *extra],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )


def start(run_dir: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, str(TRAIN), *ARGS, f"hydra.run.dir={run_dir}", *extra],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def tests_done(run_dir: Path) -> int:
    from dacorl.checkpoint import load_checkpoint

    try:
        state = load_checkpoint(run_dir)
    except Exception:  # noqa: BLE001 - being written: not yet
        return 0
    return 0 if state is None else int(state["run"]["n_tests"])


def wait_tests(run_dir: Path, proc: subprocess.Popen, n: int) -> None:
    t0 = time.time()
    while tests_done(run_dir) < n:
        if proc.poll() is not None or time.time() - t0 > 300:
            raise RuntimeError("the run ended before the fault")
        time.sleep(0.02)


def killed_after(run_dir: Path, n: int) -> Path:
    """A run SIGKILLed once its checkpoint holds ``n`` tests (an interrupted run to break)."""
    p = start(run_dir)
    wait_tests(run_dir, p, n)
    p.kill()
    p.wait()
    return run_dir


def results(run_dir: Path) -> dict | None:
    f = run_dir / "summary.json"
    if not f.exists():
        return None
    return {k: v for k, v in json.loads(f.read_text()).items() if k not in NOT_RESULTS}


_REFERENCE: list[dict] = []


def reference(tmp: Path) -> dict:
    if not _REFERENCE:
        train(tmp / "reference")
        _REFERENCE.append(results(tmp / "reference"))
    return _REFERENCE[0]


def one_line(p: subprocess.CompletedProcess) -> str:
    lines = p.stderr.strip().splitlines()
    tb = "Traceback" in p.stderr
    return f"exit {p.returncode}, {'a traceback' if tb else 'one line'}: " + (
        lines[-1][:160] if lines else "(nothing)"
    )


def same_as_reference(run_dir: Path, tmp: Path) -> str:
    r = results(run_dir)
    if r is None:
        return "no summary"
    return "summary identical" if r == reference(tmp) else "summary DIFFERS"
