"""Which code and packages a run ran on: recorded in its record and its summary."""

from __future__ import annotations

import platform
import subprocess
from importlib import metadata as importlib_metadata
from pathlib import Path

PACKAGES = ("torch", "numpy", "hydra-core", "omegaconf", "gymnasium", "mujoco", "mcap", "rerun-sdk")


def git_info() -> dict[str, str]:
    """The commit of this checkout and whether tracked files differ from it."""
    root = Path(__file__).resolve().parent.parent
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout
        return {"commit": commit or "unknown", "dirty": str(bool(dirty.strip())).lower()}
    except (OSError, subprocess.SubprocessError):
        return {"commit": "unknown", "dirty": "unknown"}


def cpu() -> dict[str, str]:
    """The CPU's model and the SIMD level torch's kernels use on it.

    Float32 results are bit-identical only on one kind of CPU (vector widths change summation
    orders), so a run and a golden summary say which kind computed them.
    """
    model = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import torch  # late: provenance is read by tools that do not train

    return {"cpu": model, "cpu_capability": torch.backends.cpu.get_cpu_capability()}


def versions() -> dict[str, str]:
    out = {"python": platform.python_version(), "host": platform.node(), **cpu()}
    for p in PACKAGES:
        try:
            out[p] = importlib_metadata.version(p)
        except importlib_metadata.PackageNotFoundError:
            out[p] = "absent"
    return out
