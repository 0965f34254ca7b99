"""What tests share besides fixtures: the repo's paths and how to run launch/train.py (a
module of its own: ``from conftest import`` is ambiguous once subdirectories have their own
conftest.py)."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TRAIN = ROOT / "launch" / "train.py"


def train(*overrides: str, check: bool = True, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run launch/train.py in a subprocess (as a user would) and return the completed process."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.run(
        [sys.executable, str(TRAIN), *overrides],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    if check and proc.returncode != 0:
        raise AssertionError(f"train.py {' '.join(overrides)} failed:\n{proc.stderr[-3000:]}")
    return proc


def smoke_dirs(base: Path, runs: dict[str, list[str]]) -> dict[str, Path]:
    """Run launch/train.py at protocol=smoke for each ``name: overrides``, all at once (they
    are independent), into ``base/<name>``; returns ``{name: run directory}``."""
    procs = {}
    for name, args in runs.items():
        out = base / name
        cmd = [
            sys.executable,
            str(TRAIN),
            "protocol=smoke",
            f"hydra.run.dir={out}",
            "progress=false",
            *args,
        ]
        procs[name] = (
            out,
            subprocess.Popen(
                cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
            ),
        )
    dirs = {}
    for name, (out, p) in procs.items():
        log, _ = p.communicate(timeout=300)
        assert p.returncode == 0, f"{name} failed:\n{log[-3000:]}"
        dirs[name] = out
    return dirs
