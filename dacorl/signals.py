"""SIGTERM and SIGINT as a request to stop at the next safe point, from the first line of the
entry point on: a signal during start-up (imports, building the run) ends the run with exit 75
like one during training, never with the default -15. Light: no torch."""

from __future__ import annotations

import os
import signal
import threading

_requested: list[str] = []  # the name of the first signal received, if any
_installed = False


def _handle(signum, frame) -> None:
    if not _requested:
        _requested.append(signal.Signals(signum).name)


def managed_here() -> bool:
    """Signals can be handled on the main thread only; under submitit, SIGTERM is part of its
    own requeue protocol (USR2 checkpoints and requeues; the job then resumes here)."""
    return threading.current_thread() is threading.main_thread() and not os.environ.get(
        "SUBMITIT_EXECUTOR"
    )


def install() -> None:
    """Turn SIGTERM/SIGINT into a stop request for the rest of the process (idempotent)."""
    global _installed
    if _installed or not managed_here():
        return
    for s in (signal.SIGTERM, signal.SIGINT):
        signal.signal(s, _handle)
    _installed = True


def requested() -> str | None:
    """The signal that asked this process to stop, or None."""
    return _requested[0] if _requested else None


def clear() -> None:
    _requested.clear()
