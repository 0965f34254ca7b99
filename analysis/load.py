"""Loading run directories into tidy pandas tables.

A run directory holds ``metrics.mcap`` (the canonical record) and, once the run finished,
``summary.json`` (a cache of the ``/summary`` record). Runs may be partial: a crashed or killed
run has no summary and possibly a truncated MCAP; it is read up to its first undecodable record,
used for what it holds, and flagged.

Parsing an MCAP of a paper-protocol run (50,000 ``/train`` records) takes a fraction of a
second, so parsed runs are cached in a pickle keyed by each file's size and mtime, in a cache
directory chosen by the caller (never inside the run directories).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import pickle
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from dacorl.tracking.reader import join_part, mcap_parts, recover_mcap

CACHE_VERSION = 3  # 2: resumed runs' part files are read; 3: a record cut after its summary
#  is whole
MCAP_NAME = "metrics.mcap"
SUMMARY_NAME = "summary.json"
#: config keys that do not change what a run computes (left out of its identity)
VOLATILE_KEYS = ("progress", "tracking")


@dataclass
class RunRecord:
    """What one run directory holds, parsed once (and cached)."""

    path: str  # relative to the loaded root, POSIX separators
    config: dict
    summary: dict | None  # the /summary record, else summary.json, else None
    has_mcap: bool
    truncated: bool  # the MCAP ended without its footer (a killed writer)
    error: str | None  # why reading the MCAP stopped early
    test_gi: np.ndarray  # (n_tests,) global iteration of each test
    test_period: np.ndarray
    test_iteration: np.ndarray
    r_ave: np.ndarray  # (n_tests,)
    test_returns: np.ndarray  # (n_tests, T) per-task test returns
    train_period: np.ndarray  # (n_iters,)
    train_iteration: np.ndarray  # 1-based iteration within the period
    train_return: np.ndarray
    contexts: list[int] = field(default_factory=list)  # per started period
    true_contexts: list[int] = field(default_factory=list)
    num_contexts: list[int] = field(default_factory=list)  # K after each period's assignment

    @property
    def finished(self) -> bool:
        return self.summary is not None

    @property
    def identity(self) -> str:
        """Hash of the resolved config: two runs with the same one computed the same thing."""
        cfg = {k: v for k, v in self.config.items() if k not in VOLATILE_KEYS}
        return hashlib.sha1(json.dumps(cfg, sort_keys=True, default=str).encode()).hexdigest()


def _iter_mcap(path: Path):
    """(records by topic, metadata by name, truncated, error) of one record file, read by the
    platform's one MCAP reader (:func:`dacorl.tracking.reader.recover_mcap`): a killed run's
    file yields what it holds."""
    rec = recover_mcap(path)
    return rec.topics, rec.metadata, not rec.complete, rec.raw_error


def _arr(records: list[dict], key: str, dtype=float) -> np.ndarray:
    return np.array([r.get(key, math.nan) for r in records], dtype=dtype)


def _config_from_summary(s: dict) -> dict:
    # A run without a readable MCAP: rebuild the identifying part of the config.
    return {"env": {"name": s.get("env")}, "method": {"name": s.get("method")},
            "seed": s.get("seed"), "tasks": {"seed": s.get("tasks_seed")},
            "protocol": {"name": s.get("protocol")}, "head_init": {"name": s.get("head_init")},
            "context": {"alpha": s.get("alpha"), "sigma": s.get("sigma")}}


class UnreadableRun(ValueError):
    """A run directory with neither a config in its MCAP nor a summary."""


def parse_run(run_dir: Path, rel: str) -> RunRecord:
    """Parse one run directory (no cache)."""
    mcap_path, sum_path = run_dir / MCAP_NAME, run_dir / SUMMARY_NAME
    topics: dict[str, list[dict]] = {}
    meta: dict[str, dict] = {}
    truncated, error = False, None
    # a resumed run: metrics.mcap, metrics.part1.mcap, ... joined as read_run joins them.
    # Only the last part's state (truncated or not) matters: an earlier killed part is
    # superseded.
    for part in mcap_parts(run_dir) if mcap_path.exists() else []:
        p_topics, p_meta, truncated, error = _iter_mcap(part)
        topics = join_part(topics, meta, p_topics, p_meta)
    summary = topics["/summary"][-1] if topics.get("/summary") else None
    if summary is not None and (error is None or error.startswith("EndOfFile")):
        # the /summary record is the run's last message and was flushed: a kill before the
        # writer closed cost only the footer (the index), none of the data
        truncated = False
    if summary is None and sum_path.exists():
        try:
            summary = json.loads(sum_path.read_text())
        except (OSError, ValueError) as e:
            error = error or f"summary.json unreadable: {e}"
    if "config" in meta:
        config = yaml.safe_load(meta["config"]["yaml"])
    elif summary is not None:
        config = _config_from_summary(summary)
    else:
        raise UnreadableRun(f"{rel}: neither a readable config in {MCAP_NAME} nor "
                            f"{SUMMARY_NAME}")
    tests, train, periods = topics.get("/test", []), topics.get("/train", []), \
        topics.get("/period", [])
    if not tests and summary is not None and not mcap_path.exists():
        # summary-only run: its R_ave curve is all there is
        tests = [{"global_iteration": g, "R_ave": r, "period": -1, "iteration": -1}
                 for g, r in zip(summary.get("eval_iterations", []), summary.get("R_ave", []),
                                 strict=False)]
    returns = [r.get("returns") or [] for r in tests]
    width = max((len(x) for x in returns), default=0)
    ret = np.full((len(returns), width), np.nan)
    for i, x in enumerate(returns):
        ret[i, :len(x)] = x
    return RunRecord(
        path=rel, config=config, summary=summary, has_mcap=mcap_path.exists(),
        truncated=bool(mcap_path.exists() and truncated), error=error,
        test_gi=_arr(tests, "global_iteration", int), test_period=_arr(tests, "period", int),
        test_iteration=_arr(tests, "iteration", int), r_ave=_arr(tests, "R_ave"),
        test_returns=ret, train_period=_arr(train, "period", int),
        train_iteration=_arr(train, "iteration", int), train_return=_arr(train, "train_return"),
        contexts=[int(p["context"]) for p in periods],
        true_contexts=[int(p["true_context"]) for p in periods],
        num_contexts=[int(p.get("num_contexts", 1)) for p in periods])


def discover(root: Path, exclude: list[Path] | None = None) -> list[Path]:
    """Run directories under ``root`` (those holding metrics.mcap or summary.json), sorted.

    Hidden directories (caches) and ``exclude`` (the analysis output) are not searched.
    """
    root = Path(root)
    skip = {Path(p).resolve() for p in exclude or []}
    found = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith(".")
                             and (Path(dirpath) / d).resolve() not in skip)
        if MCAP_NAME in filenames or SUMMARY_NAME in filenames:
            found.append(Path(dirpath))
    return sorted(found)


def _stamp(p: Path) -> tuple[int, int] | None:
    try:
        st = p.stat()
    except FileNotFoundError:
        return None
    return st.st_size, st.st_mtime_ns


class RunCache:
    """Parsed runs by absolute directory, valid while both files keep their size and mtime."""

    def __init__(self, cache_dir: Path | None):
        self.file = None if cache_dir is None else \
            Path(cache_dir) / f"runs-v{CACHE_VERSION}.pickle"
        self.entries: dict[str, tuple] = {}
        self.dirty = False
        if self.file is not None and self.file.exists():
            try:
                with open(self.file, "rb") as f:
                    self.entries = pickle.load(f)
            except Exception:  # noqa: BLE001 - a stale or damaged cache is rebuilt
                self.entries = {}

    def get(self, run_dir: Path, rel: str) -> RunRecord:
        key = (tuple(_stamp(p) for p in mcap_parts(run_dir)), _stamp(run_dir / SUMMARY_NAME))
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
        if self.file is None or not self.dirty:
            return
        self.file.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.file.with_suffix(".tmp")
        with open(tmp, "wb") as f:
            pickle.dump(self.entries, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, self.file)


def _get(d: dict, dotted: str, default=None):
    for part in dotted.split("."):
        if not isinstance(d, dict) or part not in d:
            return default
        d = d[part]
    return d


def _nan(x) -> float:
    return math.nan if x is None else float(x)


def run_metrics(rec: RunRecord) -> dict:
    """The scalar metrics of a run (SPEC 5).

    Derived from the MCAP records (what a partial run holds). A finished run's summary gives the
    metrics only it knows (generalization, episode counts) and replaces the derived ones when
    the MCAP is truncated but summary.json survived.
    """
    from dacorl.metrics import adjusted_rand_index, forgetting

    cfg = rec.config
    ipt = _get(cfg, "protocol.iterations_per_task")
    done = rec.test_iteration == ipt if ipt is not None else np.zeros(0, bool)
    # transfer matrix R_i(j): the last test of each finished period (SPEC 5)
    transfer = rec.test_returns[done].T if done.any() else np.zeros((0, 0))
    first = rec.train_iteration == 1
    early = rec.train_iteration <= 100
    out = {
        "R_bar_ave": float(rec.r_ave.mean()) if len(rec.r_ave) else math.nan,
        "forgetting": forgetting(transfer) if transfer.size else math.nan,
        "initial_performance": float(rec.train_return[first].mean()) if first.any()
        else math.nan,
        "generalization": math.nan,
        # mean training return over the first 100 iterations of every task: the area under
        # Fig. 7's curve (how fast a new task is learnt)
        "train_return_first100": float(rec.train_return[early].mean()) if early.any()
        else math.nan,
        "num_contexts": rec.num_contexts[-1] if rec.num_contexts else math.nan,
        "ari": adjusted_rand_index(rec.true_contexts, rec.contexts) if rec.contexts
        else math.nan,
        "periods_done": int(done.sum()),
        "iterations_done": len(rec.train_return),
        "episodes_context_detection": math.nan,
        "episodes_policy_learning": len(rec.train_return) * _get(cfg, "algo.batch_episodes", 0),
        "episodes_test_selection": math.nan,
        "episodes_evaluation": math.nan,
    }
    s = rec.summary
    if s is not None:
        out["generalization"] = _nan(s.get("generalization"))
        ep = s.get("episodes", {})
        for k in ("context_detection", "policy_learning", "test_selection", "evaluation"):
            out[f"episodes_{k}"] = _nan(ep.get(k))
        if rec.truncated or not rec.has_mcap:
            for k in ("R_bar_ave", "forgetting", "initial_performance", "ari"):
                out[k] = _nan(s.get(k))
            out["num_contexts"] = _nan(s.get("num_contexts"))
    out["episodes_total"] = out["episodes_context_detection"] + out["episodes_policy_learning"] \
        if not math.isnan(out["episodes_context_detection"]) else math.nan
    return out


#: identifying columns of every tidy table, in this order
ID_COLUMNS = ("path", "env", "method", "seed", "tasks_seed", "protocol", "head_init", "alpha",
              "sigma", "kd_lambda", "num_tasks", "iterations_per_task", "eval_every",
              "eval_episodes")


def _ids(rec: RunRecord) -> dict:
    c = rec.config
    return {"path": rec.path, "env": _get(c, "env.name"), "method": _get(c, "method.name"),
            "seed": _get(c, "seed"), "tasks_seed": _get(c, "tasks.seed"),
            "protocol": _get(c, "protocol.name"), "head_init": _get(c, "head_init.name"),
            "alpha": _nan(_get(c, "context.alpha")), "sigma": _nan(_get(c, "context.sigma")),
            "kd_lambda": _nan(_get(c, "method.kd_lambda")),
            "num_tasks": _get(c, "tasks.num_tasks"),
            "iterations_per_task": _get(c, "protocol.iterations_per_task"),
            "eval_every": _get(c, "protocol.eval_every"),
            "eval_episodes": _get(c, "eval.episodes")}


@dataclass
class RunSet:
    """The runs of a tree: one tidy row per run, long tables on demand."""

    root: Path
    records: list[RunRecord]
    duplicates: list[tuple[str, str]]  # (path left out, path kept): same config twice
    runs: pd.DataFrame
    #: run directories that hold no config yet (a run that has just started) or a damaged one
    unreadable: list[str] = field(default_factory=list)

    def curves(self) -> pd.DataFrame:
        """R_ave per test: one row per (run, test)."""
        frames = []
        for rec in self.records:
            n = len(rec.r_ave)
            if n:
                frames.append(pd.DataFrame({"path": [rec.path] * n,
                                            "global_iteration": rec.test_gi,
                                            "period": rec.test_period,
                                            "iteration": rec.test_iteration,
                                            "R_ave": rec.r_ave}))
        return self._with_ids(frames, ["global_iteration", "period", "iteration", "R_ave"])

    def train(self) -> pd.DataFrame:
        """Training return per policy iteration: one row per (run, iteration)."""
        frames = []
        for rec in self.records:
            n = len(rec.train_return)
            if n:
                frames.append(pd.DataFrame({"path": [rec.path] * n,
                                            "period": rec.train_period,
                                            "iteration": rec.train_iteration,
                                            "train_return": rec.train_return}))
        return self._with_ids(frames, ["period", "iteration", "train_return"])

    def _with_ids(self, frames: list[pd.DataFrame], cols: list[str]) -> pd.DataFrame:
        ids = self.runs[list(ID_COLUMNS)]
        if not frames:
            return pd.DataFrame(columns=[*ID_COLUMNS, *cols])
        return pd.concat(frames, ignore_index=True).merge(ids, on="path", how="left")[
            [*ID_COLUMNS, *cols]]

    def record(self, path: str) -> RunRecord:
        return next(r for r in self.records if r.path == path)


def _better(a: RunRecord, b: RunRecord) -> bool:
    """Whether ``a`` should be kept over ``b`` (same config): finished, then longer."""
    return (a.finished, not a.truncated, len(a.train_return)) > \
        (b.finished, not b.truncated, len(b.train_return))


def load_runs(root: str | os.PathLike, cache_dir: str | os.PathLike | None = None,
              exclude: list[Path] | None = None) -> RunSet:
    """Every run under ``root``, deduplicated by config, as a :class:`RunSet`.

    ``runs`` columns: the identifying ones (:data:`ID_COLUMNS`), the metrics of
    :func:`run_metrics`, and the flags ``finished``, ``truncated``, ``partial`` (either),
    ``status`` (a human-readable note for partial runs).
    """
    root = Path(root)
    cache = RunCache(None if cache_dir is None else Path(cache_dir))
    kept: dict[str, RunRecord] = {}
    duplicates, unreadable = [], []
    for d in discover(root, exclude):
        rel = d.relative_to(root).as_posix() if d != root else "."
        try:
            rec = cache.get(d, rel)
        except UnreadableRun:
            # a sweep that is running: a run this young has recorded nothing to analyse yet
            unreadable.append(rel)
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
    rows = []
    for rec in records:
        git = (rec.summary or {}).get("git") or {}
        row = {**_ids(rec), **run_metrics(rec), "finished": rec.finished,
               "truncated": rec.truncated, "commit": git.get("commit"),
               "dirty": None if git.get("dirty") is None else str(git["dirty"]).lower()}
        row["partial"] = not rec.finished or rec.truncated
        notes = []
        if not rec.finished:
            notes.append(f"no summary ({row['iterations_done']} iterations, "
                         f"{row['periods_done']} periods recorded)")
        if rec.truncated:
            notes.append(f"truncated MCAP ({rec.error})")
        row["status"] = "; ".join(notes) if notes else "complete"
        rows.append(row)
    runs = pd.DataFrame(rows) if rows else pd.DataFrame(columns=[*ID_COLUMNS, "R_bar_ave"])
    return RunSet(root=root, records=records, duplicates=sorted(duplicates), runs=runs,
                  unreadable=unreadable)
