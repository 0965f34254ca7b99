"""Compact results: what the tables and figures read from a tree of runs, in four files.

A results directory (``analysis/results/`` holds the published one) has

- ``runs.csv``: the tidy per-run table (:attr:`RunSet.runs`), floats written exactly;
- ``curves.csv.gz``: R_ave at every test of every run (Figs. 3, 9);
- ``train.csv.gz``: per run (by row index of ``runs.csv``) and within-task iteration, the
  mean training return over the run's periods: Fig. 7's curve (each run's metrics.mcap keeps
  every iteration; read back, ``period`` is -1 for "all periods");
- ``summaries.jsonl.gz``: each finished run's ``summary.json``, one per line, floats at 6
  significant digits and without the R_ave curve (``curves.csv.gz`` has it exactly);
- ``results.json``: the manifest (format version, run count, the commit that wrote it).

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
from pathlib import Path

import pandas as pd

from analysis.load import ID_COLUMNS, RunSet

FORMAT_VERSION = 1
MANIFEST = "results.json"
RUNS_CSV = "runs.csv"
CURVES = "curves.csv.gz"
TRAIN = "train.csv.gz"
SUMMARIES = "summaries.jsonl.gz"
#: the published results, read by ``make tables`` / ``make figures`` when outputs/ has no runs
PUBLISHED = Path(__file__).resolve().parent / "results"

_CURVE_COLUMNS = ["path", "global_iteration", "period", "iteration", "R_ave"]
_TRAIN_COLUMNS = ["run", "iteration", "train_return"]


def is_results_dir(path: str | os.PathLike) -> bool:
    return (Path(path) / MANIFEST).is_file()


def _write_gz(path: Path, text: str) -> None:
    buf = io.BytesIO()
    with gzip.GzipFile(filename="", mode="wb", fileobj=buf, mtime=0, compresslevel=9) as f:
        f.write(text.encode())
    _atomic(path, buf.getvalue())


def _atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _commit() -> str | None:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                              cwd=PUBLISHED.parent, check=True).stdout.strip() or None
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


def export(rs: RunSet, out: str | os.PathLike, include_partial: bool = False) -> list[Path]:
    """Write the results directory ``out`` from the runs ``rs``.

    Partial runs (still running, or killed) are left out unless ``include_partial``: a
    published table should hold finished runs only; the next export adds them once done.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs = rs.runs if include_partial or rs.runs.empty else rs.runs[~rs.runs["partial"]]
    runs = runs.sort_values("path").reset_index(drop=True)
    keep = set(runs["path"])
    index = {p: i for i, p in enumerate(runs["path"])}
    curves = rs.curves()
    curves = curves[curves["path"].isin(keep)][_CURVE_COLUMNS]
    train = rs.train()
    train = train[train["path"].isin(keep)]
    train = train.groupby(["path", "iteration"], as_index=False)["train_return"].mean()
    train = pd.DataFrame({"run": train["path"].map(index), "iteration": train["iteration"],
                          "train_return": train["train_return"]})[_TRAIN_COLUMNS]
    summaries = [json.dumps({"path": r.path, "summary": _compact(r.summary)}, sort_keys=True)
                 for r in sorted(rs.records, key=lambda r: r.path)
                 if r.path in keep and r.summary is not None]
    _atomic(out / RUNS_CSV, runs.to_csv(index=False).encode())
    _write_gz(out / CURVES, curves.to_csv(index=False))
    _write_gz(out / TRAIN, train.to_csv(index=False))
    _write_gz(out / SUMMARIES, "".join(s + "\n" for s in summaries))
    manifest = {"format": FORMAT_VERSION, "runs": len(runs), "commit": _commit(),
                "protocols": sorted(set(runs["protocol"])) if len(runs) else [],
                "left_out_partial": int(len(rs.runs) - len(runs)),
                # runs that repeat another's config (counted once): the report lists them
                "duplicates": [[a, b] for a, b in rs.duplicates if b in keep]}
    _atomic(out / MANIFEST, (json.dumps(manifest, indent=1, sort_keys=True) + "\n").encode())
    return [out / n for n in (RUNS_CSV, CURVES, TRAIN, SUMMARIES, MANIFEST)]


class StoredRunSet(RunSet):
    """A :class:`RunSet` read back from a results directory (no per-run records)."""

    def __init__(self, root: Path, runs: pd.DataFrame, curves: pd.DataFrame,
                 train: pd.DataFrame, duplicates: list[tuple[str, str]]):
        super().__init__(root=root, records=[], duplicates=duplicates, runs=runs)
        self._curves, self._train = curves, train

    def curves(self) -> pd.DataFrame:
        return self._with_ids([self._curves], ["global_iteration", "period", "iteration",
                                               "R_ave"])

    def train(self) -> pd.DataFrame:
        return self._with_ids([self._train], ["period", "iteration", "train_return"])


def load_results(path: str | os.PathLike) -> StoredRunSet:
    """Read a results directory written by :func:`export`."""
    path = Path(path)
    manifest = json.loads((path / MANIFEST).read_text())
    if manifest.get("format") != FORMAT_VERSION:
        raise ValueError(f"{path / MANIFEST}: format {manifest.get('format')!r}, this "
                         f"analysis reads format {FORMAT_VERSION}; re-export the runs with "
                         "python -m analysis export")
    str_cols = {c: str for c in ("path", "env", "method", "protocol", "head_init", "status")}
    runs = pd.read_csv(path / RUNS_CSV, dtype=str_cols, keep_default_na=True)
    if "status" in runs:
        runs["status"] = runs["status"].fillna("")
    curves = pd.read_csv(path / CURVES, dtype={"path": str})
    train = pd.read_csv(path / TRAIN)
    paths = runs["path"].to_numpy()
    train = pd.DataFrame({"path": paths[train["run"].to_numpy()] if len(train) else [],
                          "period": -1, "iteration": train["iteration"],
                          "train_return": train["train_return"]})
    missing = [c for c in ID_COLUMNS if c not in runs.columns]
    if missing:
        raise ValueError(f"{path / RUNS_CSV}: columns {missing} missing")
    dup = [(a, b) for a, b in manifest.get("duplicates", [])]
    return StoredRunSet(path, runs, curves, train, dup)


def load_summaries(path: str | os.PathLike) -> dict[str, dict]:
    """path -> summary of each finished run of a results directory."""
    with gzip.open(Path(path) / SUMMARIES, "rt") as f:
        return {d["path"]: d["summary"] for d in map(json.loads, f)}
