"""Reading a run's ``metrics.mcap`` back: records per topic, and the metadata.

A run killed mid-way (SIGKILL, OOM, a cluster pre-emption) leaves an MCAP without its summary
section and footer, possibly ending in a half-written chunk. Everything is therefore read in one
sequential pass (what mcap's ``NonSeekingReader`` does), which needs no footer; what a cut tail
loses is described instead of raised.

A file damaged in the middle (a flipped byte, a bad sector) loses only the records the damage
touches. Every top-level record is framed by its opcode and length, and every chunk carries a
CRC of its content: a record that does not decode (or a chunk whose CRC fails) is skipped, and
reading resumes at the next intact record, the first position from which well-formed records
lead to a chunk whose CRC checks or to the footer at the end of the file. The channels of a
damaged first chunk are taken from the file's summary section when it is intact. Only the
chunks carry CRCs (the writer leaves the data-section CRC 0): damage that leaves a metadata
record well-formed cannot be seen.

This is the platform's one MCAP reader, which ``dacorl.tracking.check`` and ``analysis`` share;
the byte-level decoding of single records is :mod:`dacorl.tracking.mcap_records`.
"""

from __future__ import annotations

import json
import logging
import os
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import EndOfFile, InvalidMagic
from mcap.records import Channel, DataEnd, Footer, Metadata

from dacorl.tracking.mcap_records import (
    _HEAD,
    MAGIC,
    _anchored,
    _Damage,
    _record_at,
    _resume_at,
    _summary_channels,
    _why,
)

log = logging.getLogger("dacorl")


@dataclass
class McapRecovery:
    """What a (possibly truncated or damaged) ``metrics.mcap`` holds, and what is missing."""

    path: Path
    topics: dict[str, list[dict]] = field(default_factory=dict)
    metadata: dict[str, dict] = field(default_factory=dict)
    complete: bool = False  # the footer was read and nothing was damaged: nothing lost
    error: str | None = None  # why records were lost, the first loss in the file (None: none)
    raw_error: str | None = None  # the same as "<type>: <message>", message empty or not
    file_bytes: int = 0
    good_bytes: int = 0  # end of the last record that decoded completely
    num_messages: int = 0
    footer: bool = False  # the footer was read (the writer finished the file)
    #: (start, end, why): byte ranges in the middle skipped as damaged; records resumed after
    damaged: list[tuple[int, int, str]] = field(default_factory=list)
    tail_error: str | None = None  # why the last records are lost (None: the footer was read)
    orphans: int = 0  # messages dropped because the chunk defining their channel was damaged

    @property
    def lost_bytes(self) -> int:
        return self.file_bytes - self.good_bytes + sum(b - a for a, b, _ in self.damaged)

    @property
    def last_iteration(self) -> int | None:
        """The largest global iteration any recovered record carries."""
        its = [
            r["global_iteration"]
            for t in ("/train", "/test", "/event")
            for r in self.topics.get(t, ())
            if "global_iteration" in r
        ]
        return max(its) if its else None

    @property
    def last_test(self) -> int | None:
        tests = self.topics.get("/test", [])
        return tests[-1]["global_iteration"] if tests else None

    def describe(self) -> str:
        """One line: e.g. ``metrics.mcap: truncated; recovered 123 messages up to global
        iteration 40 (last test 40); footer missing``."""
        name = self.path.name
        span = (
            f"{self.num_messages} messages up to global iteration {self.last_iteration} "
            f"(last test {self.last_test})"
        )
        if self.complete:
            return f"{name}: complete; {span}"
        tail = (
            "footer read"
            if self.footer
            else (
                f"footer missing; {self.file_bytes - self.good_bytes} trailing bytes undecodable "
                f"({self.tail_error})"
            )
        )
        if not self.damaged:
            what = "truncated" if self.num_messages else "unreadable"
            return f"{name}: {what}; recovered {span}; {tail}"
        regions = ", ".join(f"{a}-{b}" for a, b, _ in self.damaged[:3]) + (
            f" and {len(self.damaged) - 3} more" if len(self.damaged) > 3 else ""
        )
        lost = sum(b - a for a, b, _ in self.damaged)
        what = "damaged" if self.footer else "damaged and truncated"
        orphans = (
            f"; {self.orphans} messages of channels defined in a damaged chunk dropped"
            if self.orphans
            else ""
        )
        return (
            f"{name}: {what}; recovered {span}; {lost} damaged bytes skipped (bytes "
            f"{regions}: {self.damaged[0][2]}){orphans}; {tail}"
        )


class _Reader:
    """The state of one pass over the records of a file."""

    def __init__(self, data: bytes, rec: McapRecovery):
        self.data, self.rec = data, rec
        self.channels: dict[int, str] = {}
        self.from_summary: dict[int, str] | None = None

    def take(self, r, items) -> None:
        rec = self.rec
        for item in items:
            if isinstance(item, Channel):
                self.channels[item.id] = item.topic
                continue
            cid, msg = item
            if cid not in self.channels:  # defined in a damaged chunk: the summary knows it
                if self.from_summary is None:
                    self.from_summary = _summary_channels(self.data)
                if cid not in self.from_summary:
                    rec.orphans += 1
                    continue
                self.channels[cid] = self.from_summary[cid]
            rec.topics.setdefault(self.channels[cid], []).append(msg)
            rec.num_messages += 1
        if isinstance(r, Metadata):
            rec.metadata[r.name] = dict(r.metadata)

    def damage(self, pos: int, e: Exception, after: int) -> int | None:
        """Note the loss at ``pos``; where to read on (None: the rest is lost)."""
        data = self.data
        declared = (
            pos + _HEAD + struct.unpack_from("<Q", data, pos + 1)[0]
            if pos + _HEAD <= len(data)
            else None
        )
        nxt = _resume_at(data, pos, declared, after)
        if nxt is None:
            self.rec.tail_error = _why(e)
            self.rec.raw_error = f"{type(e).__name__}: {e}"
        else:
            self.rec.damaged.append((pos, nxt, _why(e)))
        return nxt


def _start(data: bytes, rec: McapRecovery) -> int | None:
    """Where the records begin: after the magic; a damaged magic is skipped like a record."""
    if len(data) < len(MAGIC):
        rec.tail_error, rec.raw_error = "EndOfFile", "EndOfFile: "
        return None
    if data[: len(MAGIC)] == MAGIC:
        return len(MAGIC)
    bad = InvalidMagic(tuple(data[: len(MAGIC)]))
    if _anchored(data, len(MAGIC)):
        rec.damaged.append((0, len(MAGIC), _why(bad)))
        return len(MAGIC)
    rec.tail_error, rec.raw_error = _why(bad), f"{type(bad).__name__}: {bad}"
    return None


def recover_mcap(path: str | os.PathLike) -> McapRecovery:
    """Read every intact record of ``path`` in file order; never raises on a damaged file."""
    path = Path(path)
    data = path.read_bytes()
    rec = McapRecovery(path=path, file_bytes=len(data))
    reader, pos = _Reader(data, rec), _start(data, rec)
    last = len(MAGIC) - 1  # the start of the last record read
    while pos is not None:
        try:
            end, r, items = _record_at(data, pos)
        except (EndOfFile, _Damage) as e:
            pos = reader.damage(pos, e, last)
            continue
        reader.take(r, items)
        last = pos
        if (
            isinstance(r, DataEnd)
            and r.data_section_crc
            and not rec.damaged
            and zlib.crc32(data[:pos]) != r.data_section_crc
        ):  # an undecoded alteration
            rec.damaged.append((pos, pos, "CRCValidationError: data section CRC mismatch"))
        rec.good_bytes, pos = end, end
        if isinstance(r, Footer):
            rec.footer, rec.good_bytes, pos = True, len(data), None
    rec.complete = rec.footer and not rec.damaged
    rec.error = rec.tail_error
    if rec.damaged:  # the first loss in the file; it reads as damage, never as a cut tail
        a, b, why = rec.damaged[0]
        more = f"; {len(rec.damaged) - 1} more damaged region(s)" if len(rec.damaged) > 1 else ""
        rec.error = rec.raw_error = f"damaged: bytes {a}-{b} skipped ({why}){more}"
    return rec


def read_mcap(path: str | Path) -> tuple[dict[str, list[dict]], dict[str, dict]]:
    """All records by topic (in log order) and all metadata records by name.

    A truncated or damaged file (a killed run) yields what it holds; a warning says what was
    lost.
    """
    rec = recover_mcap(path)
    if not rec.complete:
        log.warning("%s", rec.describe())
    return rec.topics, rec.metadata


def record_parts(run_dir: str | os.PathLike, stem: str, suffix: str) -> list[Path]:
    """``<stem><suffix>`` and, after resumes, ``<stem>.part1<suffix>``, ... in order."""
    run_dir = Path(run_dir)
    parts = sorted(
        run_dir.glob(f"{stem}.part*{suffix}"),
        key=lambda p: int(p.name.split(".part")[1].split(".")[0]),
    )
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


def join_part(
    topics: dict[str, list[dict]],
    meta: dict[str, dict],
    part_topics: dict[str, list[dict]],
    part_meta: dict[str, dict],
) -> dict[str, list[dict]]:
    """The history so far with the next part appended (``meta`` is updated in place).

    A part that resumed starts with a ``resume`` metadata record holding the message counts
    per topic at its checkpoint; records of earlier parts past those counts are dropped.
    """
    if "resume" in part_meta:
        counts = resume_counts(part_meta)
        gaps = resume_gaps({t: len(r) for t, r in topics.items()}, part_meta)
        if gaps:
            log.warning("%s", describe_gaps(gaps))
        topics = {t: recs[: counts.get(t, 0)] for t, recs in topics.items()}
    for t, recs in part_topics.items():
        topics.setdefault(t, []).extend(recs)
    meta.update(part_meta)
    return topics


def resume_counts(part_meta: dict[str, dict]) -> dict[str, int]:
    """The message counts per topic at the checkpoint a part resumed from (none: not resumed)."""
    if "resume" not in part_meta:
        return {}
    return json.loads(part_meta["resume"].get("counts", "{}"))


def resume_gaps(held: dict[str, int], part_meta: dict[str, dict]) -> dict[str, int]:
    """Records per topic that the history so far lacks (``held``: its records per topic) but
    the part's checkpoint had counted: lost from the earlier part's file (logged, not yet on
    disk, when it was killed), so the joined history has a hole there."""
    return {
        t: n - held.get(t, 0) for t, n in resume_counts(part_meta).items() if held.get(t, 0) < n
    }


def describe_gaps(gaps: dict[str, int]) -> str:
    lost = ", ".join(f"{n} of {t}" for t, n in sorted(gaps.items()))
    return f"the parts do not join: records before the resume point are missing ({lost})"
