"""Atomic, checksummed checkpoints of a whole run's state, as plain data.

A checkpoint file is the SHA-256 of its payload (hex, one line) followed by the payload: a
``torch.save`` of ``{"format", "version", "state"}`` where the state is plain data only
(tensors, numbers, strings, lists, tuples, dicts: :mod:`dacorl.state`). It is loaded with
``torch.load(..., weights_only=True)``, which refuses any pickled object: a file planted in a
run directory cannot run code (the checksum proves nothing about who wrote it). It is written
to a temporary file and renamed over the previous one, which is kept as
``checkpoint.prev.pt``: a corrupt or truncated latest file falls back to the previous one.
"""

from __future__ import annotations

import hashlib
import io
import logging
import os
import pickle
from pathlib import Path

import torch

from dacorl.state import STATE_FORMAT, STATE_VERSION

log = logging.getLogger("dacorl")

LATEST = "checkpoint.pt"
PREVIOUS = "checkpoint.prev.pt"


class CheckpointError(RuntimeError):
    pass


def save_checkpoint(out_dir: Path, state: dict) -> Path:
    """Write ``state`` (plain data) as the latest checkpoint; the previous one is kept."""
    buf = io.BytesIO()
    torch.save({"format": STATE_FORMAT, "version": STATE_VERSION, "state": state}, buf)
    payload = buf.getvalue()
    digest = hashlib.sha256(payload).hexdigest().encode()
    latest, prev = Path(out_dir) / LATEST, Path(out_dir) / PREVIOUS
    tmp = latest.with_suffix(".tmp")
    # No fsync: a killed process loses nothing the kernel already has; only a power cut
    # could, and fsync at every test costs more than the test itself on some disks.
    try:
        with open(tmp, "wb") as f:
            f.write(digest + b"\n" + payload)
    except BaseException:
        tmp.unlink(missing_ok=True)  # a full disk: the last good checkpoints stay as they are
        raise
    if latest.exists():
        os.replace(latest, prev)
    os.replace(tmp, latest)
    return latest


def _read(path: Path) -> dict:
    data = path.read_bytes()
    digest, _, payload = data.partition(b"\n")
    if hashlib.sha256(payload).hexdigest().encode() != digest:
        raise CheckpointError(f"{path.name}: checksum mismatch (corrupt or truncated)")
    try:
        data = torch.load(io.BytesIO(payload), weights_only=True)
    except pickle.UnpicklingError:
        raise CheckpointError(
            f"{path.name}: refused: it holds pickled objects, not plain data "
            "(loading it could run code)"
        ) from None
    if not (isinstance(data, dict) and data.get("format") == STATE_FORMAT):
        raise CheckpointError(f"{path.name}: not a checkpoint of this platform")
    if data.get("version") != STATE_VERSION:
        raise CheckpointError(
            f"{path.name}: state version {data.get('version')!r}, this "
            f"platform reads {STATE_VERSION}"
        )
    return data["state"]


def load_checkpoint(out_dir: Path) -> dict | None:
    """The state of the newest valid checkpoint in ``out_dir``, or None if there is none."""
    problems = []
    for name in (LATEST, PREVIOUS):
        path = Path(out_dir) / name
        if not path.exists():
            continue
        try:
            return _read(path)
        except (CheckpointError, EOFError, RuntimeError, ValueError) as e:
            log.warning("checkpoint %s unusable (%s); trying the previous one", path, e)
            problems.append(str(e))
    if problems:
        raise CheckpointError(
            f"no usable checkpoint in {out_dir} ({'; '.join(problems)}); "
            "delete them to start afresh"
        )
    return None
