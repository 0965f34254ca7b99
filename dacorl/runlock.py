"""An exclusive lock on a run directory for the run's lifetime (``<run dir>/.lock``).

Two processes on one directory would interleave one record and race on one checkpoint; the
second is refused with one line. ``flock`` is released by the kernel when the holder dies
(SIGKILL included), so a lock never outlives its run. A requeued SLURM job may start while
the original is still being torn down: it waits for the lock a while instead of failing.
"""

from __future__ import annotations

import fcntl
import os
import time
from pathlib import Path

from dacorl.config import ConfigError

LOCK = ".lock"


class RunDirInUse(ConfigError):
    """The run directory holds a run that this command must not touch (or one in progress)."""


class RunLock:
    def __init__(self, out_dir: Path, wait_s: float = 0.0):
        self.path, self.wait_s, self.fd = Path(out_dir) / LOCK, float(wait_s), None

    def __enter__(self) -> RunLock:
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        deadline = time.monotonic() + self.wait_s
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() >= deadline:
                    holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
                    os.close(fd)
                    raise RunDirInUse(
                        f"{self.path.parent} is in use by another process (pid "
                        f"{holder}); wait for it to end, or choose another "
                        "hydra.run.dir"
                    ) from None
                time.sleep(0.5)
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        self.fd = fd
        return self

    def __exit__(self, *exc) -> None:
        if self.fd is not None:
            fcntl.flock(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)
            self.fd = None
