"""Loading run directories into tidy pandas tables.

A run directory holds ``metrics.mcap`` (the canonical record) and, once the run finished,
``summary.json`` (a cache of the ``/summary`` record). Runs may be partial: a crashed or killed
run has no summary and possibly a truncated MCAP; it is read up to its first undecodable record,
used for what it holds, and flagged.

The pieces: :mod:`analysis.record` (one run directory parsed), :mod:`analysis.cache` (parsed
runs kept between analyses), :mod:`analysis.run_metrics` (a run's metrics and identifying
columns). Their names stay importable from here.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from analysis.cache import CACHE_VERSION, RunCache, _stamp
from analysis.departures import departures
from analysis.record import (
    MCAP_NAME,
    SUMMARY_NAME,
    VOLATILE_KEYS,
    BrokenRun,
    RunRecord,
    UnreadableRun,
    _arr,
    _config_from_summary,
    _iter_mcap,
    parse_run,
)
from analysis.run_metrics import ID_COLUMNS, _get, _ids, _nan, run_metrics

__all__ = [
    "CACHE_VERSION",
    "ID_COLUMNS",
    "MCAP_NAME",
    "SUMMARY_NAME",
    "VOLATILE_KEYS",
    "BrokenRun",
    "RunCache",
    "RunRecord",
    "RunSet",
    "UnreadableRun",
    "discover",
    "load_runs",
    "parse_run",
    "run_metrics",
]
#: private helpers importable from here as before the split
_REEXPORTED = (_arr, _config_from_summary, _get, _ids, _iter_mcap, _nan, _stamp)


def discover(root: Path, exclude: list[Path] | None = None) -> list[Path]:
    """Run directories under ``root`` (those holding metrics.mcap or summary.json), sorted.

    Hidden directories (caches) and ``exclude`` (the analysis output) are not searched.
    """
    root = Path(root)
    skip = {Path(p).resolve() for p in exclude or []}
    found = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(
            d
            for d in dirnames
            if not d.startswith(".") and (Path(dirpath) / d).resolve() not in skip
        )
        if MCAP_NAME in filenames or SUMMARY_NAME in filenames:
            found.append(Path(dirpath))
    return sorted(found)


def finished_summaries(root: Path, protocol: str | None = None) -> list[tuple[Path, dict]]:
    """(run directory, its ``summary.json``) of every finished run under ``root``, sorted, of
    ``protocol`` only if given: for reports that need no record but the summary (JSON,
    nothing executed)."""
    out = []
    for d in discover(root):
        f = d / SUMMARY_NAME
        if f.is_file():
            s = json.loads(f.read_text())
            if protocol is None or s.get("protocol") == protocol:
                out.append((d, s))
    return out


def train_records(run_dir: Path) -> list[dict]:
    """A run's ``/train`` records (one per update, resumed parts joined) in update order."""
    from dacorl.tracking.reader import read_run

    topics, _ = read_run(run_dir)
    return sorted(topics.get("/train", []), key=lambda r: r["global_iteration"])


@dataclass
class RunSet:
    """The runs of a tree: one tidy row per run, long tables on demand."""

    root: Path
    records: list[RunRecord]
    duplicates: list[tuple[str, str]]  # (path left out, path kept): same config twice
    runs: pd.DataFrame
    #: run directories that hold no config yet (a run that has just started)
    unreadable: list[str] = field(default_factory=list)
    #: (path, reason): run directories that cannot be trusted (a summary that is not valid
    #: JSON or not what dacorl/summary.py writes, an unreadable file), left out
    broken: list[tuple[str, str]] = field(default_factory=list)

    def curves(self) -> pd.DataFrame:
        """R_ave per test: one row per (run, test)."""
        frames = []
        for rec in self.records:
            n = len(rec.r_ave)
            if n:
                frames.append(
                    pd.DataFrame(
                        {
                            "path": [rec.path] * n,
                            "global_iteration": rec.test_gi,
                            "period": rec.test_period,
                            "iteration": rec.test_iteration,
                            "R_ave": rec.r_ave,
                        }
                    )
                )
        return self._with_ids(frames, ["global_iteration", "period", "iteration", "R_ave"])

    def train(self) -> pd.DataFrame:
        """Training return per policy iteration: one row per (run, iteration)."""
        frames = []
        for rec in self.records:
            n = len(rec.train_return)
            if n:
                frames.append(
                    pd.DataFrame(
                        {
                            "path": [rec.path] * n,
                            "period": rec.train_period,
                            "iteration": rec.train_iteration,
                            "train_return": rec.train_return,
                        }
                    )
                )
        return self._with_ids(frames, ["period", "iteration", "train_return"])

    def _with_ids(self, frames: list[pd.DataFrame], cols: list[str]) -> pd.DataFrame:
        ids = self.runs[list(ID_COLUMNS)]
        if not frames:
            return pd.DataFrame(columns=[*ID_COLUMNS, *cols])
        return pd.concat(frames, ignore_index=True).merge(ids, on="path", how="left")[
            [*ID_COLUMNS, *cols]
        ]

    def record(self, path: str) -> RunRecord:
        return next(r for r in self.records if r.path == path)


def _better(a: RunRecord, b: RunRecord) -> bool:
    """Whether ``a`` should be kept over ``b`` (same config): finished, then longer."""
    return (a.finished, not a.truncated, len(a.train_return)) > (
        b.finished,
        not b.truncated,
        len(b.train_return),
    )


def _row(rec: RunRecord) -> dict:
    """The tidy row of one run: ids, metrics, flags and a status note for partial runs."""
    git = (rec.summary or {}).get("git") or {}
    row = {
        **_ids(rec),
        **run_metrics(rec),
        "finished": rec.finished,
        "truncated": rec.truncated,
        "commit": git.get("commit"),
        "dirty": None if git.get("dirty") is None else str(git["dirty"]).lower(),
    }
    row["partial"] = not rec.finished or rec.truncated
    notes = []
    if not rec.finished:
        notes.append(
            f"no summary ({row['iterations_done']} iterations, "
            f"{row['periods_done']} periods recorded)"
        )
    if rec.truncated:
        error = rec.error or ""
        notes.append(
            f"damaged MCAP ({error.removeprefix('damaged: ')})"
            if error.startswith("damaged: ")
            else f"truncated MCAP ({rec.error})"
        )
    row["status"] = "; ".join(notes) if notes else "complete"
    # the task-to-context assignment of every started period (Table III counts one run per
    # seed and assignment)
    row["assignments"] = " ".join(map(str, rec.contexts))
    # the overrides that make it a variant of its cell's experiment (analysis/departures.py)
    row["departures"] = departures(rec.overrides, row["method"])
    return row


def load_runs(
    root: str | os.PathLike,
    cache_dir: str | os.PathLike | None = None,
    exclude: list[Path] | None = None,
) -> RunSet:
    """Every run under ``root``, deduplicated by config, as a :class:`RunSet`.

    ``runs`` columns: the identifying ones (:data:`ID_COLUMNS`), the metrics of
    :func:`run_metrics`, and the flags ``finished``, ``truncated``, ``partial`` (either),
    ``status`` (a human-readable note for partial runs). A run that cannot be read is never
    fatal: it is listed in ``unreadable`` (nothing recorded yet) or ``broken`` (with the
    reason) and left out.
    """
    root = Path(root)
    cache = RunCache(None if cache_dir is None else Path(cache_dir))
    kept: dict[str, RunRecord] = {}
    duplicates, unreadable, broken = [], [], []
    for d in discover(root, exclude):
        rel = d.relative_to(root).as_posix() if d != root else "."
        try:
            rec = cache.get(d, rel)
        except UnreadableRun:
            # a sweep that is running: a run this young has recorded nothing to analyse yet
            unreadable.append(rel)
            continue
        except BrokenRun as e:
            broken.append((rel, str(e)))
            continue
        except Exception as e:  # noqa: BLE001 - one unreadable run never stops the analysis
            broken.append((rel, f"unreadable ({type(e).__name__}: {e})"))
            continue
        prev = kept.get(rec.identity)
        if prev is None:
            kept[rec.identity] = rec
        elif _better(rec, prev):
            duplicates.append((prev.path, rec.path))
            kept[rec.identity] = rec
        else:
            duplicates.append((rec.path, prev.path))
    cache.save()
    records = sorted(kept.values(), key=lambda r: r.path)
    rows = [_row(rec) for rec in records]
    runs = pd.DataFrame(rows) if rows else pd.DataFrame(columns=[*ID_COLUMNS, "R_bar_ave"])
    return RunSet(
        root=root,
        records=records,
        duplicates=sorted(duplicates),
        runs=runs,
        unreadable=unreadable,
        broken=broken,
    )
