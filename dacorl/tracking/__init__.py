"""Run records: a Tracker fanning out to the sinks ``tracking.sinks`` names (MCAP always;
rerun unless ``tracking.rerun=false``)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from dacorl.registry import SINKS
from dacorl.tracking.base import TOPICS, Sink, Tracker
from dacorl.tracking.mcap_sink import McapSink
from dacorl.tracking.reader import McapRecovery, read_mcap, read_run, recover_mcap

__all__ = [
    "TOPICS",
    "McapRecovery",
    "McapSink",
    "Sink",
    "Tracker",
    "make_sinks",
    "part_name",
    "read_mcap",
    "read_run",
    "recover_mcap",
    "register_sink",
    "sink_names",
]


def part_name(stem: str, suffix: str, part: int) -> str:
    """``metrics.mcap`` for a run's first part; ``metrics.part1.mcap`` ... after resumes."""
    return f"{stem}{suffix}" if part == 0 else f"{stem}.part{part}{suffix}"


def _mcap(cfg, out_dir: Path, part: int) -> Sink:
    return McapSink(Path(out_dir) / part_name("metrics", ".mcap", part))


def _rerun(cfg, out_dir: Path, part: int) -> Sink:
    from dacorl.tracking.rerun_sink import RerunSink  # rerun loads only when asked for

    return RerunSink.from_config(cfg, Path(out_dir) / part_name("run", ".rrd", part))


#: tracking.sinks name -> builder(cfg, out_dir, part) (names: dacorl.registry.SINKS)
SINK_BUILDERS: dict[str, Callable[..., Sink]] = {"mcap": _mcap, "rerun": _rerun}


def register_sink(name: str, about: str, builder: Callable[..., Sink]) -> None:
    """Add a sink (a plug-in or a test): ``builder(cfg, out_dir, part) -> Sink``."""
    SINKS[name] = about
    SINK_BUILDERS[name] = builder


def sink_names(cfg) -> list[str]:
    """``tracking.sinks`` in order, without rerun when ``tracking.rerun=false``."""
    t = cfg.tracking
    return [s for s in t.get("sinks", ["mcap", "rerun"]) if s != "rerun" or t.rerun]


def make_sinks(cfg, out_dir: Path, part: int = 0) -> list[Sink]:
    """The sinks of ``tracking.sinks`` (``metrics.mcap`` always; ``run.rrd`` unless
    ``tracking.rerun=false``). A resumed run (part > 0) writes new part files: neither format
    can be appended to once its writer was killed."""
    return [SINK_BUILDERS[name](cfg, out_dir, part) for name in sink_names(cfg)]
