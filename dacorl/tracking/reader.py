"""Reading a run's ``metrics.mcap`` back: records per topic, and the metadata.

A run killed mid-way (SIGKILL, OOM, a cluster pre-emption) leaves an MCAP without its summary
section and footer, possibly ending in a half-written chunk. Everything is therefore read in one
sequential pass (what mcap's ``NonSeekingReader`` does), which needs no footer, and reading
stops at the first record that cannot be decoded: what came before is kept, and the loss is
described instead of raised.
"""

from __future__ import annotations

import json
import logging
import os
from dataclasses import dataclass, field
from pathlib import Path

from mcap.records import Channel, Footer, Message, Metadata
from mcap.stream_reader import StreamReader

log = logging.getLogger("dacorl")


@dataclass
class McapRecovery:
    """What a (possibly truncated) ``metrics.mcap`` holds, and what is missing."""

    path: Path
    topics: dict[str, list[dict]] = field(default_factory=dict)
    metadata: dict[str, dict] = field(default_factory=dict)
    complete: bool = False  # the footer was read: the writer finished the file
    error: str | None = None  # why reading stopped early (None when complete)
    raw_error: str | None = None  # the same as "<type>: <message>", message empty or not
    file_bytes: int = 0
    good_bytes: int = 0  # end of the last record that decoded completely
    num_messages: int = 0

    @property
    def lost_bytes(self) -> int:
        return self.file_bytes - self.good_bytes

    @property
    def last_iteration(self) -> int | None:
        """The largest global iteration any recovered record carries."""
        its = [r["global_iteration"] for t in ("/train", "/test", "/event")
               for r in self.topics.get(t, ()) if "global_iteration" in r]
        return max(its) if its else None

    @property
    def last_test(self) -> int | None:
        tests = self.topics.get("/test", [])
        return tests[-1]["global_iteration"] if tests else None

    def describe(self) -> str:
        """One line: e.g. ``metrics.mcap: truncated; recovered 123 messages up to global
        iteration 40 (last test 40); footer missing``."""
        name = self.path.name
        span = (f"{self.num_messages} messages up to global iteration {self.last_iteration} "
                f"(last test {self.last_test})")
        if self.complete:
            return f"{name}: complete; {span}"
        what = "truncated" if self.num_messages else "unreadable"
        return (f"{name}: {what}; recovered {span}; footer missing; {self.lost_bytes} "
                f"trailing bytes undecodable ({self.error})")


def recover_mcap(path: str | os.PathLike) -> McapRecovery:
    """Read every complete record of ``path`` in file order; never raises on a damaged tail."""
    path = Path(path)
    rec = McapRecovery(path=path, file_bytes=path.stat().st_size)
    channels: dict[int, str] = {}
    with open(path, "rb") as f:
        # validate_crcs: a chunk cut or garbled by the kill is rejected rather than half-read
        stream = StreamReader(f, validate_crcs=True)
        try:
            for r in stream.records:
                if isinstance(r, Channel):
                    channels[r.id] = r.topic
                elif isinstance(r, Message):
                    rec.topics.setdefault(channels[r.channel_id], []).append(
                        json.loads(r.data))
                    rec.num_messages += 1
                elif isinstance(r, Metadata):
                    rec.metadata[r.name] = dict(r.metadata)
                elif isinstance(r, Footer):
                    rec.complete = True
                # the reader does not buffer ahead, and a chunk's messages are yielded only
                # after the whole chunk was read and checked: tell() is the end of good data
                rec.good_bytes = f.tell()
        except Exception as e:  # noqa: BLE001 - any decoding error marks the end of the data
            rec.error = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
            rec.raw_error = f"{type(e).__name__}: {e}"
    if rec.complete:
        rec.good_bytes = rec.file_bytes
    return rec


def read_mcap(path: str | Path) -> tuple[dict[str, list[dict]], dict[str, dict]]:
    """All records by topic (in log order) and all metadata records by name.

    A truncated file (a killed run) yields what it holds; a warning says what was lost.
    """
    rec = recover_mcap(path)
    if not rec.complete:
        log.warning("%s", rec.describe())
    return rec.topics, rec.metadata


def record_parts(run_dir: str | os.PathLike, stem: str, suffix: str) -> list[Path]:
    """``<stem><suffix>`` and, after resumes, ``<stem>.part1<suffix>``, ... in order."""
    run_dir = Path(run_dir)
    parts = sorted(run_dir.glob(f"{stem}.part*{suffix}"),
                   key=lambda p: int(p.name.split(".part")[1].split(".")[0]))
    first = run_dir / f"{stem}{suffix}"
    return ([first] if first.exists() else []) + parts


def mcap_parts(run_dir: str | os.PathLike) -> list[Path]:
    """``metrics.mcap`` and, after resumes, ``metrics.part1.mcap``, ... in order."""
    return record_parts(run_dir, "metrics", ".mcap")


def read_run(run_dir: str | os.PathLike) -> tuple[dict[str, list[dict]], dict[str, dict]]:
    """All records of a run directory, its resumed parts joined into one history.

    Each later part starts with a ``resume`` metadata record holding the message counts per
    topic at the checkpoint it resumed from; what an earlier part logged after that checkpoint
    (work the resumed run redid) is dropped.
    """
    topics: dict[str, list[dict]] = {}
    meta: dict[str, dict] = {}
    for path in mcap_parts(run_dir):
        topics = join_part(topics, meta, *read_mcap(path))
    return topics, meta


def join_part(topics: dict[str, list[dict]], meta: dict[str, dict],
              part_topics: dict[str, list[dict]], part_meta: dict[str, dict]
              ) -> dict[str, list[dict]]:
    """The history so far with the next part appended (``meta`` is updated in place).

    A part that resumed starts with a ``resume`` metadata record holding the message counts
    per topic at its checkpoint; records of earlier parts past those counts are dropped.
    """
    if "resume" in part_meta:
        counts = json.loads(part_meta["resume"].get("counts", "{}"))
        topics = {t: recs[: counts.get(t, 0)] for t, recs in topics.items()}
    for t, recs in part_topics.items():
        topics.setdefault(t, []).extend(recs)
    meta.update(part_meta)
    return topics
