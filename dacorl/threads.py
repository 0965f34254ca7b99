"""One compute thread per process: several times faster here for these small networks.

Both torch and numpy's OpenBLAS default to one thread per core; on a shared 2-core machine
their spinning threads made the batch-16 numpy forward ~10x slower. Parallelise across
processes (sweeps), never threads.
"""

from __future__ import annotations

import torch
from threadpoolctl import threadpool_limits

_limits = None


def use_one_thread() -> None:
    global _limits
    torch.set_num_threads(1)
    if _limits is None:  # keep the limiter alive: it holds the setting for the process
        _limits = threadpool_limits(limits=1)
