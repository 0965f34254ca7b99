"""Fault injection on smoke runs: each case breaks a run the way the world does, then checks
what the platform did. Prints a table (case, expected, observed, verdict); exit 1 if any fails.

    .venv/bin/python launch/faults.py            # all cases (about 3 minutes here)
    .venv/bin/python launch/faults.py tmpfs      # the cases whose name contains "tmpfs"

The full-disk case mounts a small tmpfs (root only); elsewhere it says so and is skipped.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from fault_runs import (  # launch/, beside this script
    ARGS,
    ROOT,
    TRAIN,
    killed_after,
    one_line,
    reference,
    same_as_reference,
    start,
    train,
    wait_tests,
)

CASES: list[tuple[str, str, Callable[[Path], str]]] = []


def case(name: str, expected: str):
    def add(fn):
        CASES.append((name, expected, fn))
        return fn

    return add


# ---- the cases -------------------------------------------------------------------------------
@case("sigkill after test 1, resume", "resume finishes; summary identical")
def sigkill_early(tmp: Path) -> str:
    d = killed_after(tmp / "run", 1)
    r = train(d, "resume=true")
    return f"exit {r.returncode}; {same_as_reference(d, tmp)}"


@case("sigkill after test 10, resume", "resume finishes; summary identical")
def sigkill_late(tmp: Path) -> str:
    d = killed_after(tmp / "run", 10)
    r = train(d, "resume=true")
    return f"exit {r.returncode}; {same_as_reference(d, tmp)}"


@case("sigterm mid-run, resume", "exit 75; resume finishes; summary identical")
def sigterm(tmp: Path) -> str:
    d = tmp / "run"
    p = start(d)
    wait_tests(d, p, 3)
    p.send_signal(signal.SIGTERM)
    p.communicate(timeout=120)
    r = train(d, "resume=true")
    return f"exit {p.returncode}; resume exit {r.returncode}; {same_as_reference(d, tmp)}"


@case("sigterm during start-up", "exit 75, one line")
def sigterm_startup(tmp: Path) -> str:
    d = tmp / "run"
    p = start(d, "method=cdkd")
    t0 = time.time()
    while not (d / "train.log").exists() and p.poll() is None and time.time() - t0 < 120:
        time.sleep(0.01)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    tb = "Traceback" in err
    return f"exit {p.returncode}, {'a traceback' if tb else 'one line'}"


def _flip(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))


@case("corrupt latest checkpoint", "falls back to the previous; summary identical")
def corrupt_latest(tmp: Path) -> str:
    d = killed_after(tmp / "run", 4)
    _flip(d / "checkpoint.pt")
    r = train(d, "resume=true")
    return f"exit {r.returncode}; {same_as_reference(d, tmp)}"


@case("both checkpoints corrupt", "exit 2, one line naming both")
def corrupt_both(tmp: Path) -> str:
    d = killed_after(tmp / "run", 4)
    _flip(d / "checkpoint.pt")
    _flip(d / "checkpoint.prev.pt")
    return one_line(train(d, "resume=true"))


class _Planted:
    def __init__(self, marker: str):
        self.marker = marker

    def __reduce__(self):
        return (exec, (f"open({self.marker!r}, 'w').write('ran')",))


@case("planted pickle as checkpoint.pt", "refused, one line; no code runs")
def planted(tmp: Path) -> str:
    d = killed_after(tmp / "run", 2)
    marker = tmp / "ran"
    payload = pickle.dumps(
        {"format": "dacorl-run-state", "version": 2, "state": _Planted(str(marker))}, protocol=2
    )
    for name in ("checkpoint.pt", "checkpoint.prev.pt"):
        (d / name).write_bytes(hashlib.sha256(payload).hexdigest().encode() + b"\n" + payload)
    r = train(d, "resume=true")
    return one_line(r) + ("; CODE RAN" if marker.exists() else "; no code ran")


@case("two processes on one run directory", "the second refused (exit 2, one line)")
def two_processes(tmp: Path) -> str:
    d = tmp / "run"
    p = start(d)
    wait_tests(d, p, 1)
    second = train(d, "resume=true")
    p.communicate(timeout=300)
    return f"second: {one_line(second)}; first exit {p.returncode}"


@case("resume with another config", "exit 2, one line naming the key")
def other_config(tmp: Path) -> str:
    d = killed_after(tmp / "run", 2)
    return one_line(train(d, "resume=true", "context.alpha=5"))


@case("a sweep job refused on a finished run's directory", "exit 2; the finished run kept")
def refused_sweep(tmp: Path) -> str:
    sweep = tmp / "sweep"
    train(sweep / "0_navigation_type1_dacorl_seed0")
    before = (sweep / "0_navigation_type1_dacorl_seed0" / "summary.json").read_bytes()
    r = subprocess.run(
        [
            sys.executable,
            str(TRAIN),
            "-m",
            *ARGS,
            "seed=0,1",
            "eval.episodes=0",
            f"hydra.sweep.dir={sweep}",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    f = sweep / "0_navigation_type1_dacorl_seed0" / "summary.json"
    kept = f.exists() and f.read_bytes() == before
    return f"exit {r.returncode}; finished run {'kept' if kept else 'LOST'}"


def _mount_tmpfs(path: Path, size: str) -> bool:
    path.mkdir(parents=True, exist_ok=True)
    return (
        subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], capture_output=True
        ).returncode
        == 0
    )


@case(
    "full disk (tmpfs), then more space and resume",
    "exit 75, one line; no *.tmp left; resume finishes identical",
)
def full_disk(tmp: Path) -> str:
    mnt = tmp / "tmpfs"
    if os.geteuid() != 0 or not _mount_tmpfs(mnt, "400k"):
        return "SKIPPED: cannot mount a tmpfs here"
    try:
        d = mnt / "run"
        r = train(d, "tracking.rerun=false")
        temps = sorted(p.name for p in d.glob("*.tmp"))
        subprocess.run(["mount", "-o", "remount,size=64m", str(mnt)], check=True)
        again = train(d, "tracking.rerun=false", "resume=true")
        return (
            f"{one_line(r)}; temporaries {temps or 'none'}; resume exit {again.returncode};"
            f" {same_as_reference(d, tmp)}"
        )
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def verdict(expected: str, observed: str) -> str:
    bad = ("DIFFERS", "LOST", "CODE RAN", "Traceback", "a traceback", "no summary")
    if observed.startswith("SKIPPED"):
        return "skipped"
    if any(b in observed for b in bad):
        return "FAIL"
    want = [w.strip() for w in expected.replace(";", ",").split(",")]
    codes = [w for w in want if w.startswith("exit ")]
    return "ok" if all(c in observed for c in codes) else "FAIL"


def main(argv: list[str]) -> int:
    rows = []
    with tempfile.TemporaryDirectory() as root:
        root = Path(root)
        reference(root)
        for name, expected, fn in CASES:
            if argv and not any(a in name for a in argv):
                continue
            tmp = root / "".join(c if c.isalnum() else "_" for c in name)  # a Hydra value
            tmp.mkdir()
            t0 = time.time()
            try:
                observed = fn(tmp)
            except Exception as e:  # noqa: BLE001 - a case that breaks is a failed case
                observed = f"the case itself failed: {type(e).__name__}: {e}"
            rows.append((name, expected, observed, verdict(expected, observed), time.time() - t0))
            shutil.rmtree(tmp, ignore_errors=True)
    print("| case | expected | observed | verdict | s |\n|---|---|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} | {r[4]:.0f} |")
    return 1 if any(r[3] == "FAIL" for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
