"""Parsed runs cached between two analyses, keyed by each record file's size and mtime.

Parsing an MCAP of a paper-protocol run (50,000 ``/train`` records) takes a fraction of a
second, so parsed runs are cached in a cache directory chosen by the caller (never inside the
run directories).

The cache is plain data, never a pickle: a cache directory may sit in a tree of someone else's
runs, and loading it must not run code. ``runs-v<N>.npz`` holds a JSON index (each run's key,
config, summary, flags) as bytes and the record arrays, and is read with
``np.load(..., allow_pickle=False)``. Anything else (an older ``runs-v3.pickle``, a file of
another version, a damaged or foreign file) is never unpickled: it is ignored and rebuilt.
"""

from __future__ import annotations

import json
import os
from dataclasses import fields
from pathlib import Path

import numpy as np

from analysis.departures import OVERRIDES
from analysis.record import ARRAY_FIELDS, SUMMARY_NAME, RunRecord, parse_run
from analysis.schema import summary_problem
from dacorl.tracking.reader import mcap_parts

CACHE_VERSION = 5  # 2: resumed runs' part files are read; 3: a record cut after its summary
#  is whole; 4: plain data (a JSON index and arrays in .npz, no pickle), summaries checked
#  against the schema, records after mid-file MCAP damage recovered; 5: the run's overrides
CACHE_NAME = f"runs-v{CACHE_VERSION}.npz"
_PLAIN_FIELDS = tuple(f.name for f in fields(RunRecord) if f.name not in ARRAY_FIELDS)


def _stamp(p: Path) -> list[int] | None:
    try:
        st = p.stat()
    except FileNotFoundError:
        return None
    return [st.st_size, st.st_mtime_ns]


def _key(run_dir: Path) -> list:
    """What a cached record of ``run_dir`` is valid for: every file parse_run reads."""
    return [
        [_stamp(p) for p in mcap_parts(run_dir)],
        _stamp(run_dir / SUMMARY_NAME),
        _stamp(run_dir / OVERRIDES),
    ]


def _plain(x) -> bool:
    """Whether ``x`` survives a JSON round trip as itself (str keys, JSON scalars)."""
    if isinstance(x, dict):
        return all(isinstance(k, str) and _plain(v) for k, v in x.items())
    if isinstance(x, list):
        return all(map(_plain, x))
    return x is None or isinstance(x, str | int | float | bool)


def _record(entry: dict, flat: dict[str, np.ndarray]) -> RunRecord:
    """A record back from its index entry and the arrays; raises on anything unexpected."""
    plain = {k: entry[k] for k in _PLAIN_FIELDS}
    arr = {}
    for k in ARRAY_FIELDS:
        name, start, shape = entry["arrays"][k]
        size = int(np.prod(shape))
        if not 0 <= start <= start + size <= flat[name].size:
            raise ValueError("not a record")
        arr[k] = flat[name][start : start + size].reshape(shape).copy()
    if not isinstance(plain["config"], dict) or any(
        a.dtype.kind not in "iuf" for a in arr.values()
    ):
        raise ValueError("not a record")
    if plain["summary"] is not None and summary_problem(plain["summary"]) is not None:
        raise ValueError("not a summary")
    return RunRecord(**plain, **arr)


def _read(file: Path) -> dict[str, tuple[list, RunRecord]]:
    with np.load(file, allow_pickle=False) as z:  # refuses object arrays: no code runs
        index = json.loads(bytes(z["index"]).decode())
        if index.get("version") != CACHE_VERSION:
            return {}
        flat = {name: z[name] for name in z.files if name != "index"}
    return {e["dir"]: (e["key"], _record(e, flat)) for e in index["runs"]}


def _write(file: Path, entries: dict[str, tuple[list, RunRecord]]) -> None:
    """Every record's plain fields in a JSON index, its arrays in one flat array per field and
    dtype (a few large arrays load much faster than many small ones)."""
    index, parts = [], {}
    for d, (key, rec) in sorted(entries.items()):
        plain = {k: getattr(rec, k) for k in _PLAIN_FIELDS}
        if not _plain(plain):
            continue  # e.g. a date in a config: parsed afresh next time
        where = {}
        for k in ARRAY_FIELDS:
            a = np.asarray(getattr(rec, k))
            chunks = parts.setdefault(f"{k}.{a.dtype.str}", [])
            where[k] = [f"{k}.{a.dtype.str}", sum(c.size for c in chunks), list(a.shape)]
            chunks.append(a.ravel())
        index.append({"dir": d, "key": key, "arrays": where, **plain})
    arrays = {name: np.concatenate(c) for name, c in parts.items()}
    text = json.dumps({"version": CACHE_VERSION, "runs": index})
    arrays["index"] = np.frombuffer(text.encode(), dtype=np.uint8)
    file.parent.mkdir(parents=True, exist_ok=True)
    tmp = file.with_name(file.name + ".tmp")
    with open(tmp, "wb") as f:
        np.savez(f, **arrays)
    os.replace(tmp, file)


class RunCache:
    """Parsed runs by absolute directory, valid while their files keep their size and mtime."""

    def __init__(self, cache_dir: Path | None):
        self.file = None if cache_dir is None else Path(cache_dir) / CACHE_NAME
        self.entries: dict[str, tuple[list, RunRecord]] = {}
        self.dirty = False
        if self.file is not None and self.file.is_file():
            try:
                self.entries = _read(self.file)
            except Exception:  # noqa: BLE001 - a stale, damaged or foreign cache is rebuilt
                self.entries = {}

    def get(self, run_dir: Path, rel: str) -> RunRecord:
        key = _key(run_dir)
        hit = self.entries.get(str(run_dir.resolve()))
        if hit is not None and hit[0] == key:
            rec = hit[1]
            rec.path = rel  # the same directory may be loaded through another root
            return rec
        rec = parse_run(run_dir, rel)
        self.entries[str(run_dir.resolve())] = (key, rec)
        self.dirty = True
        return rec

    def save(self) -> None:
        if self.file is not None and self.dirty:
            _write(self.file, self.entries)
