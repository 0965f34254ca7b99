"""Compact results: what the tables and figures read from a tree of runs, in four files.

A results directory (``analysis/results/`` holds the published one) has

- ``runs.csv``: the tidy per-run table (:attr:`RunSet.runs`), floats written exactly;
- ``results.json``: the manifest (format version, run count, the commit that wrote it);
- ``runs/<protocol>/<env>/<method>/``, one shard per table cell, each with, keyed by run path:

  - ``curves.csv.gz``: R_ave at every test of every run (Figs. 3, 9);
  - ``train.csv.gz``: per run and within-task iteration, the mean training return over the
    run's periods: Fig. 7's curve (each run's metrics.mcap keeps every iteration; read back,
    ``period`` is -1 for "all periods");
  - ``test_returns.csv.gz``: per run and test, the T per-task test returns;
  - ``summaries.jsonl.gz``: each finished run's ``summary.json``, one per line, floats at 6
    significant digits and without the R_ave curve (``curves.csv.gz`` has it exactly).

Sharding keeps each file small (a paper-protocol run's test returns are ~90 kB) and makes an
export rewrite only the cells whose runs changed. Format 1 (one file of each, ``train`` and
``test_returns`` keyed by row index of runs.csv) is still read, and an export into it
rewrites it as format 2.

The tables are built from ``runs.csv`` alone, so tables made from a results directory are
byte for byte those made from the runs it was exported from (a test checks it). The gzip files
carry no timestamp, so exporting the same runs twice gives the same bytes.
"""

from __future__ import annotations

import gzip
import io
import json
import os
import subprocess
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from analysis.load import RunSet
from analysis.results_read import (
    _CURVE_COLUMNS,
    CURVES,
    FORMAT_VERSION,
    MANIFEST,
    PER_RUN,
    PUBLISHED,
    RUNS_CSV,
    SHARDS,
    SUMMARIES,
    TESTS,
    TRAIN,
    StoredRunSet,
    _git_columns,
    _read_runs,
    is_results_dir,
    load_results,
    load_summaries,
)
from dacorl.files import write_atomic

__all__ = [
    "PUBLISHED",
    "Exported",
    "StoredRunSet",
    "export",
    "is_results_dir",
    "load_results",
    "load_summaries",
    "on_main",
    "provenance_problem",
]


def _write_gz(path: Path, text: str) -> None:
    buf = io.BytesIO()
    with gzip.GzipFile(filename="", mode="wb", fileobj=buf, mtime=0, compresslevel=9) as f:
        f.write(text.encode())
    write_atomic(path, buf.getvalue())


def _commit() -> str | None:
    try:
        return (
            subprocess.run(
                ["git", "rev-parse", "HEAD"],
                capture_output=True,
                text=True,
                cwd=PUBLISHED.parent,
                check=True,
            ).stdout.strip()
            or None
        )
    except (OSError, subprocess.CalledProcessError):
        return None


#: summary keys left out of summaries.jsonl.gz: curves.csv.gz holds them exactly
_CURVE_KEYS = ("R_ave", "eval_iterations")


def _round(x):
    if isinstance(x, float):
        return float(f"{x:.6g}")
    if isinstance(x, list):
        return [_round(v) for v in x]
    if isinstance(x, dict):
        return {k: _round(v) for k, v in x.items()}
    return x


def _compact(summary: dict) -> dict:
    return _round({k: v for k, v in summary.items() if k not in _CURVE_KEYS})


def provenance_problem(summary: dict | None, commits_on_main) -> str | None:
    """Why a finished run may not be published, or None: it must come from a clean tree at a
    commit on main (``commits_on_main(commit) -> bool``), as its summary's ``git`` records."""
    g = (summary or {}).get("git") or {}
    commit, dirty = g.get("commit"), str(g.get("dirty")).lower()
    if dirty != "false":
        return f"ran from a dirty tree (git.dirty={g.get('dirty')!r}) at {commit}"
    if not commit or commit == "unknown":
        return "records no commit"
    if not commits_on_main(commit):
        return f"ran at commit {commit}, which is not on main"
    return None


def on_main(repo: Path = PUBLISHED.parent):
    """``commit -> bool``: whether the commit is an ancestor of (or is) main in ``repo``."""
    known: dict[str, bool] = {}

    def check(commit: str) -> bool:
        if commit not in known:
            try:
                known[commit] = (
                    subprocess.run(
                        ["git", "merge-base", "--is-ancestor", commit, "main"],
                        cwd=repo,
                        capture_output=True,
                        timeout=30,
                    ).returncode
                    == 0
                )
            except (OSError, subprocess.SubprocessError):
                known[commit] = False
        return known[commit]

    return check


@dataclass
class Exported:
    files: list[Path]
    added: int  # runs of ``rs`` written
    kept: int  # runs already in ``out`` kept as they were
    partial: int  # partial runs of ``rs`` left out
    refused: list[tuple[str, str]]  # (path, reason): finished runs that may not be published


def _publishable(rs: RunSet, include_partial: bool, commits_on_main):
    """(runs to write, partial runs left out, summaries by path, refused (path, reason))."""
    runs = rs.runs if include_partial or rs.runs.empty else rs.runs[~rs.runs["partial"]]
    partial = len(rs.runs) - len(runs)
    summaries = {r.path: r.summary for r in rs.records if r.summary is not None}
    refused = []
    if commits_on_main is not False and len(runs):
        check = commits_on_main or on_main()
        for path in runs["path"]:
            why = provenance_problem(summaries.get(path), check) if path in summaries else None
            if why:
                refused.append((path, why))
        runs = runs[~runs["path"].isin({p for p, _ in refused})]
    return _git_columns(runs, summaries), partial, summaries, refused  # what was checked


@dataclass
class _Tables:
    """What a results directory holds, before it is written."""

    runs: pd.DataFrame
    curves: pd.DataFrame
    train: pd.DataFrame
    tests: pd.DataFrame
    duplicates: list[tuple[str, str]]
    summaries: dict[str, dict]  # compact, by path


def _merge_old(out: Path, new: _Tables) -> int:
    """Add to ``new`` the runs ``out`` already holds that ``new`` does not hold again; how
    many were kept. A run ``new`` holds again is replaced whole: none of its old rows stay."""
    old = load_results(out)
    keep_old = ~old.runs["path"].isin(set(new.runs["path"]))
    kept = set(old.runs["path"][keep_old])

    def old_rows(df: pd.DataFrame) -> pd.DataFrame:
        return df[df["path"].isin(kept)]

    new.curves = pd.concat([old_rows(old.curves()), new.curves], ignore_index=True)
    new.train = pd.concat([old_rows(old.train()), new.train], ignore_index=True)
    new.tests = pd.concat([old_rows(old.test_returns()), new.tests], ignore_index=True)
    new.duplicates = old.duplicates + new.duplicates
    stored = {p: s for p, s in load_summaries(out).items() if p in kept}
    old_runs = old.runs[keep_old].copy()
    if "commit" not in old_runs:  # exports before 2026-12-16: provenance from summaries
        old_runs = _git_columns(old_runs, stored)
    new.runs = pd.concat([old_runs, new.runs], ignore_index=True)
    new.summaries = {**stored, **new.summaries}
    return int(keep_old.sum())


def _unique(df: pd.DataFrame, keys: list[str], what: str) -> pd.DataFrame:
    """``df`` sorted by ``keys``, which must identify its rows: a run's row twice is a bug."""
    dup = df.duplicated(subset=keys)
    if dup.any():
        row = df[dup].iloc[0]
        raise ValueError(f"{what}: {int(dup.sum())} repeated rows, e.g. {dict(row[keys])}")
    return df.sort_values(keys, kind="stable").reset_index(drop=True)


def _cells(runs: pd.DataFrame) -> dict[str, Path]:
    """path -> its shard directory, SHARDS/<protocol>/<env>/<method>: one per table cell, so
    each file stays small and an export rewrites only the cells whose runs changed."""
    cols = (runs[c] for c in ("path", "protocol", "env", "method"))
    return {p: Path(SHARDS, str(pr), str(e), str(m)) for p, pr, e, m in zip(*cols, strict=True)}


def _write(out: Path, t: _Tables, partial: int) -> list[Path]:
    runs = _unique(t.runs, ["path"], RUNS_CSV)
    keep = set(runs["path"])
    curves = t.curves[t.curves["path"].isin(keep)][_CURVE_COLUMNS]
    curves = _unique(curves, ["path", "global_iteration"], CURVES)
    train = t.train[t.train["path"].isin(keep)]
    train = train.groupby(["path", "iteration"], as_index=False)["train_return"].mean()
    tests = _unique(t.tests[t.tests["path"].isin(keep)], ["path", "test"], TESTS)
    cell = _cells(runs)
    files: list[Path] = []
    for rel in sorted(set(cell.values())):
        mine = {p for p, c in cell.items() if c == rel}
        (out / rel).mkdir(parents=True, exist_ok=True)
        lines = [
            json.dumps({"path": p, "summary": t.summaries[p]}, sort_keys=True) + "\n"
            for p in sorted(mine)
            if p in t.summaries
        ]
        for name, df in ((CURVES, curves), (TRAIN, train), (TESTS, tests)):
            _write_gz(out / rel / name, df[df["path"].isin(mine)].to_csv(index=False))
        _write_gz(out / rel / SUMMARIES, "".join(lines))
        files += [out / rel / n for n in PER_RUN]
    _remove_stale(out, set(files))
    write_atomic(out / RUNS_CSV, runs.to_csv(index=False).encode())
    manifest = {
        "format": FORMAT_VERSION,
        "runs": len(runs),
        "commit": _commit(),
        "protocols": sorted(set(runs["protocol"])) if len(runs) else [],
        "commits": sorted({c for c in runs["commit"] if isinstance(c, str)}),
        "left_out_partial": partial,
        # runs that repeat another's config (counted once): the report lists them
        "duplicates": sorted({(a, b) for a, b in t.duplicates if b in keep}),
    }
    write_atomic(out / MANIFEST, (json.dumps(manifest, indent=1, sort_keys=True) + "\n").encode())
    return [out / RUNS_CSV, *files, out / MANIFEST]


def _remove_stale(out: Path, files: set[Path]) -> None:
    """Remove per-run files this export did not write: format 1's top-level files (now read
    back into the shards) and the shards of cells that no longer hold a run."""
    for name in PER_RUN:
        for f in [out / name, *(out / SHARDS).glob(f"*/*/*/{name}")]:
            if f.exists() and f not in files:
                f.unlink()
    for d in sorted((out / SHARDS).glob("**/"), key=lambda d: -len(d.parts)):
        if d.is_dir() and not any(d.iterdir()):
            d.rmdir()


def _changed(out: Path, runs: pd.DataFrame) -> list[tuple[str, str]]:
    """(path, reason) for each finished run of ``out`` that ``runs`` holds again with other
    results (another commit or another R_bar_ave): replacing it takes ``replace``."""
    old = _read_runs(out)
    both = runs.merge(old, on="path", suffixes=("", "_old"))
    changed = []
    for r in both.itertuples(index=False):
        if str(r.partial_old).lower() == "true":
            continue  # a partial run published with --include-partial: its end replaces it
        same_commit = pd.isna(r.commit_old) or r.commit_old == r.commit
        same_result = r.R_bar_ave == r.R_bar_ave_old or (
            pd.isna(r.R_bar_ave) and pd.isna(r.R_bar_ave_old)
        )
        if same_commit and same_result:
            continue  # the same run again
        changed.append(
            (
                r.path,
                f"already published from {str(r.commit_old)[:9]} (R_bar_ave "
                f"{r.R_bar_ave_old:.4g}); this copy is from {str(r.commit)[:9]} (R_bar_ave "
                f"{r.R_bar_ave:.4g}); --replace replaces it",
            )
        )
    return changed


def export(
    rs: RunSet,
    out: str | os.PathLike,
    include_partial: bool = False,
    commits_on_main=None,
    merge: bool = True,
    replace: bool = False,
) -> Exported:
    """Write the results directory ``out`` from the runs ``rs``, merged into what it holds.

    Partial runs (still running, or killed) are left out unless ``include_partial``: a
    published table should hold finished runs only; the next export adds them once done.
    A finished run from a dirty tree or from a commit not on main is refused (left out, with
    its reason) unless ``commits_on_main`` is False (tests). With ``merge`` the runs already in
    ``out`` stay. A run ``rs`` holds again (same path) replaces its published copy whole if it
    is the same run (same commit and R_bar_ave) or the copy was partial; a published finished
    run with other results is kept, and the new one refused, unless ``replace``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs, partial, summaries, refused = _publishable(rs, include_partial, commits_on_main)
    merging = merge and is_results_dir(out)
    if merging and not replace and len(runs):
        changed = _changed(out, runs)
        refused = refused + changed
        runs = runs[~runs["path"].isin({p for p, _ in changed})]
    mine = set(runs["path"])  # a refused run's rows and summary go nowhere

    def only(df: pd.DataFrame) -> pd.DataFrame:
        return df[df["path"].isin(mine)]

    t = _Tables(
        runs,
        only(rs.curves()),
        only(rs.train()),
        only(_test_returns(rs)),
        [(a, b) for a, b in rs.duplicates],
        {p: _compact(s) for p, s in summaries.items() if p in mine},
    )
    kept = _merge_old(out, t) if merging else 0
    files = _write(out, t, partial)
    return Exported(files, len(t.runs) - kept, kept, partial, refused)


def _test_returns(rs: RunSet) -> pd.DataFrame:
    """Per run and test, the T per-task test returns (6 significant digits, space-separated):
    every table can be recomputed from these (SPEC 5's transfer matrix is their subset)."""
    rows = []
    for rec in rs.records:
        for i, ret in enumerate(rec.test_returns):
            rows.append((rec.path, i, " ".join(f"{x:.6g}" for x in ret)))
    return pd.DataFrame(rows, columns=["path", "test", "returns"])
