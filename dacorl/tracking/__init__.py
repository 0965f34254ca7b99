"""Run records: a Tracker fanning out to sinks (MCAP always; rerun when enabled)."""

from __future__ import annotations

from pathlib import Path

from dacorl.tracking.base import TOPICS, Sink, Tracker
from dacorl.tracking.mcap_sink import McapSink
from dacorl.tracking.reader import read_mcap

__all__ = ["TOPICS", "McapSink", "Sink", "Tracker", "make_sinks", "read_mcap"]


def make_sinks(cfg, out_dir: Path) -> list[Sink]:
    """The sinks a run writes to, from ``cfg.tracking``: ``metrics.mcap`` is always written."""
    return [McapSink(Path(out_dir) / "metrics.mcap")]
