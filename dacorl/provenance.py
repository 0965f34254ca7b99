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


def versions() -> dict[str, str]:
    out = {"python": platform.python_version(), "host": platform.node()}
    for p in PACKAGES:
        try:
            out[p] = importlib_metadata.version(p)
        except importlib_metadata.PackageNotFoundError:
            out[p] = "absent"
    return out
