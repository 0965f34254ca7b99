"""Run records: a Tracker fanning out to sinks (MCAP always; rerun when enabled)."""

from __future__ import annotations

from pathlib import Path

from dacorl.tracking.base import TOPICS, Sink, Tracker
from dacorl.tracking.mcap_sink import McapSink
from dacorl.tracking.reader import McapRecovery, read_mcap, read_run, recover_mcap

__all__ = ["TOPICS", "McapRecovery", "McapSink", "Sink", "Tracker", "make_sinks", "part_name",
           "read_mcap", "read_run", "recover_mcap"]


def part_name(stem: str, suffix: str, part: int) -> str:
    """``metrics.mcap`` for a run's first part; ``metrics.part1.mcap`` ... after resumes."""
    return f"{stem}{suffix}" if part == 0 else f"{stem}.part{part}{suffix}"


def make_sinks(cfg, out_dir: Path, part: int = 0) -> list[Sink]:
    """The sinks a run writes to, from ``cfg.tracking``: ``metrics.mcap`` always, ``run.rrd``
    unless ``tracking.rerun=false``. A resumed run (part > 0) writes new part files: neither
    format can be appended to once its writer was killed."""
    sinks: list[Sink] = [McapSink(Path(out_dir) / part_name("metrics", ".mcap", part))]
    if cfg.tracking.rerun:
        from dacorl.tracking.rerun_sink import RerunSink  # rerun loads only when asked for

        sinks.append(RerunSink.from_config(cfg, Path(out_dir) / part_name("run", ".rrd", part)))
    return sinks
