"""Check a run directory's records and say what a killed run kept.

    python -m dacorl.tracking.check RUN_DIR [RUN_DIR ...]

One line per file, e.g. ``metrics.mcap: truncated; recovered 123 messages up to global
iteration 40 (last test 40); footer missing; ...``. Exit status: 0 when every file is complete
(the run finished), 1 when something is truncated but what it holds was recovered, 2 when a
record is missing, nothing could be read, or a resumed run's parts leave a hole (an earlier
part lost records that the checkpoint it resumed from had counted).
"""

from __future__ import annotations

import argparse
import json
import struct
import sys
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

from dacorl.tracking.reader import (
    McapRecovery,
    describe_gaps,
    mcap_parts,
    record_parts,
    recover_mcap,
    resume_counts,
    resume_gaps,
)

OK, TRUNCATED, BROKEN = 0, 1, 2

# RRD framing as written by rerun-sdk 0.41 (checked against its files, not a documented
# format): a 12-byte stream header ("RRF2", version, options), then messages of
# (kind: u64 LE, length: u64 LE, payload). Kinds 1-3 carry data; 0 ends a stream and is
# followed by the footer, which a killed writer never reaches.
_RRD_HEADER = 12
_RRD_DATA_KINDS = {1, 2, 3}


@dataclass
class RrdRecovery:
    path: Path
    readable: bool = False
    footer: bool = False
    salvaged: bool = False  # the file ended mid-message; read up to the last whole one
    file_bytes: int = 0
    good_bytes: int = 0
    rows: int = 0
    last_iteration: int | None = None
    last_test: int | None = None
    error: str | None = None

    @property
    def complete(self) -> bool:
        return self.readable and self.footer and not self.salvaged

    def describe(self) -> str:
        name = self.path.name
        if not self.readable:
            return f"{name}: unreadable ({self.error})"
        span = (
            f"{self.rows} rows up to global iteration {self.last_iteration} "
            f"(last test {self.last_test})"
        )
        if self.complete:
            return f"{name}: complete; {span}"
        cut = (
            f"; {self.file_bytes - self.good_bytes} trailing bytes of a half-written "
            "message dropped"
            if self.salvaged
            else ""
        )
        return f"{name}: truncated; recovered {span}; footer missing{cut}"


def _last_whole_message(data: bytes) -> int:
    """Byte offset just past the last complete data message of an RRD stream."""
    off = _RRD_HEADER
    while off + 16 <= len(data):
        kind, n = struct.unpack_from("<QQ", data, off)
        if kind not in _RRD_DATA_KINDS or off + 16 + n > len(data):
            break
        off += 16 + n
    return off


def _scan_rrd(path: Path, rec: RrdRecovery) -> None:
    from rerun.chunk import RrdReader  # rerun loads only when an .rrd is checked

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        reader = RrdReader(path)
        chunks = list(reader.stream())
    rec.footer = not any("no footer" in str(w.message) for w in caught)
    iters: list[int] = []
    tests: list[int] = []
    for c in chunks:
        if c.is_static or "iteration" not in c.timeline_names:
            continue
        col = c.to_record_batch().column("iteration").to_pylist()
        rec.rows += c.num_rows
        iters.extend(v for v in col if v is not None)
        if c.entity_path == "/metrics/R_ave":
            tests.extend(v for v in col if v is not None)
    rec.last_iteration = max(iters) if iters else None
    rec.last_test = max(tests) if tests else None
    rec.readable = True


def recover_rrd(path: str | Path) -> RrdRecovery:
    """What ``run.rrd`` holds; a file cut mid-message is read up to its last whole message."""
    path = Path(path)
    rec = RrdRecovery(path=path, file_bytes=path.stat().st_size)
    rec.good_bytes = rec.file_bytes
    try:
        _scan_rrd(path, rec)
        return rec
    except Exception as e:  # noqa: BLE001 - fall back to the salvage below
        rec.error = f"{type(e).__name__}: {e}"
    data = path.read_bytes()
    good = _last_whole_message(data)
    if good <= _RRD_HEADER or good == len(data):
        return rec
    with tempfile.TemporaryDirectory() as tmp:
        cut = Path(tmp) / path.name
        cut.write_bytes(data[:good])  # the original stays untouched
        try:
            _scan_rrd(cut, rec)
        except Exception as e:  # noqa: BLE001
            rec.error = f"{type(e).__name__}: {e}"
            return rec
    rec.salvaged, rec.footer, rec.good_bytes, rec.error = True, False, good, None
    return rec


def _planned_iterations(m: McapRecovery) -> int | None:
    """T * iterations_per_task from the config the run recorded, if it is there."""
    yaml = m.metadata.get("config", {}).get("yaml")
    if not yaml:
        return None
    try:
        from omegaconf import OmegaConf

        c = OmegaConf.create(yaml)
        return int(c.tasks.num_tasks) * int(c.protocol.iterations_per_task)
    except Exception:  # noqa: BLE001 - an old or partial config: no plan to compare with
        return None


def _read_summary(path: Path) -> dict | str:
    """The summary, or why it cannot be read (invalid JSON, not an object)."""
    try:
        s = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        return f"unreadable ({type(e).__name__})"
    return s if isinstance(s, dict) else f"unreadable (a {type(s).__name__}, not an object)"


def check_run(run_dir: str | Path) -> tuple[int, list[str]]:
    """(status, report lines) for one run directory; see the module docstring."""
    run_dir = Path(run_dir)
    lines: list[str] = [f"{run_dir}:"]
    status = OK
    # A resumed run has part files; an earlier part cut short by the kill it resumed from is
    # expected, so only the last part decides the status.
    mcaps = mcap_parts(run_dir)
    m = None
    held: dict[str, int] = {}  # records per topic of the parts joined so far
    for i, path in enumerate(mcaps):
        m = recover_mcap(path)
        last = i == len(mcaps) - 1
        if gaps := resume_gaps(held, m.metadata):  # a hole in the history: records are lost
            lines.append(f"  {path.name}: {describe_gaps(gaps)}")
            status = BROKEN
        if "resume" in m.metadata:
            counts = resume_counts(m.metadata)
            held = {t: min(n, counts.get(t, 0)) for t, n in held.items()}
        for t, recs in m.topics.items():
            held[t] = held.get(t, 0) + len(recs)
        lines.append("  " + m.describe() + ("" if last else "; superseded by the next part"))
        if last:
            status = max(status, OK if m.complete else TRUNCATED if m.num_messages else BROKEN)
    if not mcaps:
        lines.append("  metrics.mcap: missing")
        status = BROKEN
    rrds = record_parts(run_dir, "run", ".rrd")
    for i, path in enumerate(rrds):
        r = recover_rrd(path)
        last = i == len(rrds) - 1
        lines.append("  " + r.describe() + ("" if last else "; superseded by the next part"))
        if last:
            status = max(status, OK if r.complete else TRUNCATED if r.readable else BROKEN)
    if not rrds:
        lines.append("  run.rrd: absent (tracking.rerun=false?)")
    summary = run_dir / "summary.json"
    s = _read_summary(summary) if summary.exists() else None
    if isinstance(s, str):  # unreadable: say why, as a broken file
        lines.append(f"  summary.json: {s}")
        status = BROKEN
    elif s is not None:
        lines.append(
            f"  summary.json: run finished ({s.get('iterations')} iterations, "
            f"R_bar_ave {s.get('R_bar_ave')})"
        )
    else:
        planned = _planned_iterations(m) if m else None
        done = m.last_iteration if m else None
        of = f" of {planned}" if planned else ""
        lines.append(
            f"  summary.json: missing: the run stopped at global iteration "
            f"{done}{of}; tests after the last one above are lost"
        )
        status = max(status, TRUNCATED)
    return status, lines


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m dacorl.tracking.check",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("run_dirs", nargs="+", type=Path, metavar="RUN_DIR")
    args = p.parse_args(argv)
    worst = OK
    for d in args.run_dirs:
        if not d.is_dir():
            print(f"{d}: not a directory", file=sys.stderr)
            worst = BROKEN
            continue
        status, lines = check_run(d)
        print("\n".join(lines))
        worst = max(worst, status)
    return worst


if __name__ == "__main__":
    sys.exit(main())
