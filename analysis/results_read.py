"""A results directory's file names and format version, and reading one back
(:func:`load_results`, :func:`load_summaries`). The format is described in
:mod:`analysis.results`, which writes it and re-exports everything here."""

from __future__ import annotations

import gzip
import json
import os
from pathlib import Path

import pandas as pd

from analysis.load import ID_COLUMNS, RunSet

#: 2: the per-run files are sharded by cell (SHARDS), keyed by run path; 1: one file each,
#: ``train`` and ``test_returns`` keyed by row index of runs.csv (still read)
FORMAT_VERSION = 2
READS = (1, 2)
MANIFEST = "results.json"
RUNS_CSV = "runs.csv"
CURVES = "curves.csv.gz"
TRAIN = "train.csv.gz"
SUMMARIES = "summaries.jsonl.gz"
TESTS = "test_returns.csv.gz"
#: format 2: the directory of shards, one per table cell: SHARDS/<protocol>/<env>/<method>/
SHARDS = "runs"
PER_RUN = (CURVES, TRAIN, TESTS, SUMMARIES)
#: the published results, read by ``make tables`` / ``make figures`` when outputs/ has no runs
PUBLISHED = Path(__file__).resolve().parent / "results"

_CURVE_COLUMNS = ["path", "global_iteration", "period", "iteration", "R_ave"]


def is_results_dir(path: str | os.PathLike) -> bool:
    return (Path(path) / MANIFEST).is_file()


def shard_files(path: Path, name: str) -> list[Path]:
    """The files ``name`` (one of PER_RUN) of a results directory: its shards (format 2), or
    the one top-level file (format 1), in a fixed order."""
    shards = sorted((path / SHARDS).glob(f"*/*/*/{name}"))
    return shards or [p for p in (path / name,) if p.exists()]


def _read_csvs(path: Path, name: str, **kw) -> pd.DataFrame | None:
    files = shard_files(path, name)
    if not files:
        return None
    return pd.concat([pd.read_csv(f, **kw) for f in files], ignore_index=True)


def _git_columns(runs: pd.DataFrame, summaries: dict) -> pd.DataFrame:
    """``runs`` with the commit and dirty flag its summaries record."""
    git = [(summaries.get(p) or {}).get("git") or {} for p in runs["path"]]
    return runs.assign(
        commit=[g.get("commit") for g in git],
        dirty=[None if g.get("dirty") is None else str(g["dirty"]).lower() for g in git],
    )


class StoredRunSet(RunSet):
    """A :class:`RunSet` read back from a results directory (no per-run records)."""

    def __init__(
        self,
        root: Path,
        runs: pd.DataFrame,
        curves: pd.DataFrame,
        train: pd.DataFrame,
        duplicates: list[tuple[str, str]],
        tests: pd.DataFrame | None = None,
    ):
        super().__init__(root=root, records=[], duplicates=duplicates, runs=runs)
        self._curves, self._train = curves, train
        self._tests = pd.DataFrame(columns=["path", "test", "returns"]) if tests is None else tests

    def test_returns(self) -> pd.DataFrame:
        """path, test (index within the run), returns (the T values, space-separated)."""
        return self._tests

    def curves(self) -> pd.DataFrame:
        return self._with_ids([self._curves], ["global_iteration", "period", "iteration", "R_ave"])

    def train(self) -> pd.DataFrame:
        return self._with_ids([self._train], ["period", "iteration", "train_return"])


def load_results(path: str | os.PathLike) -> StoredRunSet:
    """Read a results directory written by :func:`analysis.results.export`."""
    path = Path(path)
    manifest = _manifest(path)
    runs = _read_runs(path)
    curves = _read_csvs(path, CURVES, dtype={"path": str})
    if curves is None:
        curves = pd.DataFrame(columns=_CURVE_COLUMNS)
    paths = runs["path"].to_numpy()
    train = _read_train(path, paths)
    missing = [c for c in ID_COLUMNS if c not in runs.columns]
    if missing:
        raise ValueError(f"{path / RUNS_CSV}: columns {missing} missing")
    tests = _read_tests(path, paths)
    dup = [(a, b) for a, b in manifest.get("duplicates", [])]
    return StoredRunSet(path, runs, curves, train, dup, tests)


def _manifest(path: Path) -> dict:
    """The manifest, if this analysis reads its format."""
    manifest = json.loads((path / MANIFEST).read_text())
    if manifest.get("format") not in READS:
        raise ValueError(
            f"{path / MANIFEST}: format {manifest.get('format')!r}, this "
            f"analysis reads formats {list(READS)}; re-export the runs with "
            "python -m analysis export"
        )
    return manifest


def _read_runs(path: Path) -> pd.DataFrame:
    """runs.csv, with the columns older exports lack filled from their summaries."""
    str_cols = {
        c: str
        for c in (
            "path",
            "env",
            "method",
            "protocol",
            "head_init",
            "status",
            "commit",
            "dirty",
            "assignments",
            "departures",
        )
    }
    runs = pd.read_csv(path / RUNS_CSV, dtype=str_cols, keep_default_na=True)
    if "status" in runs:
        runs["status"] = runs["status"].fillna("")
    if "commit" not in runs or "assignments" not in runs:
        # exports before 2026-12-17 lack these columns: the summaries hold them
        summaries = load_summaries(path)
        if "commit" not in runs:
            runs = _git_columns(runs, summaries)
        if "assignments" not in runs:
            runs["assignments"] = [
                " ".join(map(str, (summaries.get(p) or {}).get("context_assignments") or []))
                for p in runs["path"]
            ]
    runs["assignments"] = runs["assignments"].fillna("")
    # exports before 2026-12-17 lack it: their runs count as their experiments' (the next export
    # from the run directories fills it)
    runs["departures"] = runs["departures"].fillna("") if "departures" in runs else ""
    return runs


def _path_column(t: pd.DataFrame, paths) -> pd.Series | list:
    """The run paths of a per-run table: its ``path`` column (format 2) or, from format 1,
    its ``run`` row indices into runs.csv."""
    if "path" in t:
        return t["path"].astype(str)
    return paths[t["run"].to_numpy()] if len(t) else []


def _read_train(path: Path, paths) -> pd.DataFrame:
    """train.csv.gz, by run path (``period`` -1: all periods)."""
    train = _read_csvs(path, TRAIN)
    if train is None:
        train = pd.DataFrame(columns=["path", "iteration", "train_return"])
    return pd.DataFrame(
        {
            "path": _path_column(train, paths),
            "period": -1,
            "iteration": train["iteration"],
            "train_return": train["train_return"],
        }
    )


def _read_tests(path: Path, paths) -> pd.DataFrame | None:
    """test_returns.csv.gz by run path, or None (exports before 2026-12-16 have none)."""
    t = _read_csvs(path, TESTS, dtype={"returns": str, "path": str}, keep_default_na=False)
    if t is None:
        return None
    return pd.DataFrame(
        {
            "path": _path_column(t, paths),
            "test": t["test"],
            "returns": t["returns"],
        }
    )


def load_summaries(path: str | os.PathLike) -> dict[str, dict]:
    """path -> summary of each finished run of a results directory."""
    out: dict[str, dict] = {}
    for file in shard_files(Path(path), SUMMARIES):
        with gzip.open(file, "rt") as f:
            out.update((d["path"], d["summary"]) for d in map(json.loads, f))
    return out
