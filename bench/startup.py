"""How long ``launch/train.py`` takes to refuse bad input, against the torch import a run
pays before its first iteration, side by side (interleaved subprocesses, one process
timing them all).

The entry point loads ``dacorl.runner`` (and with it torch) only once the config passed its
checks, so a refusal costs Python, Hydra's composition and the checks, not torch's import.
``bench_startup()`` returns the figures; ``python -m bench --startup`` prints them.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _seconds(cmd: list[str]) -> float:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, check=False)
    return time.perf_counter() - t0


def bench_startup(repeats: int = 5) -> dict:
    """Median wall seconds over ``repeats`` interleaved rounds of: a refused command (a
    negative ``context.alpha``), an import of ``dacorl.runner`` (torch included) and an
    empty interpreter."""
    with tempfile.TemporaryDirectory() as tmp:
        cmds = {
            "refused": [
                sys.executable,
                "launch/train.py",
                "context.alpha=-1",
                "protocol=smoke",
                f"hydra.run.dir={tmp}/run",
            ],
            "import_runner": [sys.executable, "-c", "import dacorl.runner"],
            "python": [sys.executable, "-c", "pass"],
        }
        times: dict[str, list[float]] = {k: [] for k in cmds}
        for _ in range(repeats):
            for k, cmd in cmds.items():
                times[k].append(_seconds(cmd))
        refused_left_a_dir = (Path(tmp) / "run").exists()
    return {
        "repeats": repeats,
        "median_s": {k: statistics.median(v) for k, v in times.items()},
        "refused_left_a_dir": refused_left_a_dir,
    }


def print_startup(r: dict) -> None:
    m = r["median_s"]
    print(
        f"start-up (median of {r['repeats']}, s): a refused command {m['refused']:.2f}, "
        f"importing dacorl.runner (torch) {m['import_runner']:.2f}, an empty python "
        f"{m['python']:.2f}"
        + ("; the refused command left a run directory" if r["refused_left_a_dir"] else "")
    )
