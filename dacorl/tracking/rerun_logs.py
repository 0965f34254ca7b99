"""Small pieces of the rerun sink: the run's log lines into its recording, and the resolved
config as recording properties."""

from __future__ import annotations

import json
import logging
import time
from typing import Any

import rerun as rr

_LEVELS = {
    "WARNING": "WARN",
    "CRITICAL": "CRITICAL",
    "ERROR": "ERROR",
    "INFO": "INFO",
    "DEBUG": "DEBUG",
}


def flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    """Dotted keys -> plain values; lists become JSON text so one key holds one value."""
    out: dict[str, Any] = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(flatten(v, f"{prefix}{k}."))
        return out
    key = prefix[:-1]
    if isinstance(d, bool | int | float | str):
        out[key] = d
    else:
        out[key] = json.dumps(d, default=str)
    return out


class LogHandler(logging.Handler):
    """Forwards log lines into this run's recording (rerun's own handler logs to whichever
    recording is the thread's default, which is not this one)."""

    def __init__(self, sink):
        super().__init__(level=logging.INFO)
        self.sink = sink

    def emit(self, record: logging.LogRecord) -> None:
        try:
            s = self.sink
            s._set_time(s._gi, time.time_ns())
            s.rec.log(
                f"logs/{record.name.replace('.', '/')}",
                rr.TextLog(
                    record.getMessage(), level=_LEVELS.get(record.levelname, record.levelname)
                ),
            )
        except Exception:  # noqa: BLE001 - logging must never take the run down
            self.handleError(record)
