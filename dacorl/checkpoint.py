"""Atomic, checksummed checkpoints of a whole run's state.

A checkpoint file is the SHA-256 of its payload (hex, one line) followed by the payload (a
``torch.save`` of the state). It is written to a temporary file and renamed over the
previous one, which is kept as ``checkpoint.prev.pt``: a corrupt or truncated latest file falls
back to the previous one.
"""

from __future__ import annotations

import hashlib
import io
import logging
import os
from pathlib import Path

import torch

log = logging.getLogger("dacorl")

LATEST = "checkpoint.pt"
PREVIOUS = "checkpoint.prev.pt"


class CheckpointError(RuntimeError):
    pass


def save_checkpoint(out_dir: Path, state: dict) -> Path:
    buf = io.BytesIO()
    torch.save(state, buf)
    payload = buf.getvalue()
    digest = hashlib.sha256(payload).hexdigest().encode()
    latest, prev = Path(out_dir) / LATEST, Path(out_dir) / PREVIOUS
    tmp = latest.with_suffix(".tmp")
    # No fsync: a killed process loses nothing the kernel already has; only a power cut
    # could, and fsync at every test costs more than the test itself on some disks.
    with open(tmp, "wb") as f:
        f.write(digest + b"\n" + payload)
    if latest.exists():
        os.replace(latest, prev)
    os.replace(tmp, latest)
    return latest


def _read(path: Path) -> dict:
    data = path.read_bytes()
    digest, _, payload = data.partition(b"\n")
    if hashlib.sha256(payload).hexdigest().encode() != digest:
        raise CheckpointError(f"{path.name}: checksum mismatch (corrupt or truncated)")
    return torch.load(io.BytesIO(payload), weights_only=False)


def load_checkpoint(out_dir: Path) -> dict | None:
    """The newest valid checkpoint in ``out_dir``, or None if there is none at all."""
    found = False
    for name in (LATEST, PREVIOUS):
        path = Path(out_dir) / name
        if not path.exists():
            continue
        found = True
        try:
            return _read(path)
        except (CheckpointError, EOFError, RuntimeError, ValueError) as e:
            log.warning("checkpoint %s unusable (%s); trying the previous one", path, e)
    if found:
        raise CheckpointError(f"no valid checkpoint in {out_dir}: all are corrupt; delete them "
                              "to start afresh")
    return None
