"""Reading the runs to compare: the run directories under the paths given, each run's test
series from its MCAP record (:class:`Run`), and labels that tell apart runs sharing a method."""

from __future__ import annotations

import logging
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

METRICS = {
    "R_ave": "R_ave (test return)",
    "R_bar_ave": "R-bar_ave so far",
    "forgetting": "Forgetting so far",
    "K": "K_t (contexts so far)",
}
#: config keys that never tell two methods apart
_IGNORED = ("seed", "tracking", "progress", "resume", "hydra")
#: keys tried first to tell apart runs that share a method name
_LABEL_KEYS = ("env.name", "protocol.name", "head_init.name", "algo.name", "tasks.num_tasks")


@dataclass
class Run:
    path: Path
    config: dict
    method: str
    seed: int
    finished: bool
    gi: np.ndarray  # (n_tests,)
    values: dict[str, np.ndarray]  # metric -> (n_tests,)
    summary: dict | None
    episodes: dict | None = None  # the last /episodes record
    label: str = ""
    extras: dict = field(default_factory=dict)


def _flat(d, prefix: str = "") -> dict:
    out = {}
    for k, v in (d or {}).items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def run_dirs(paths: list[str | Path]) -> list[Path]:
    """Run directories: each path that holds ``metrics.mcap``, else those below it."""
    from analysis.load import discover

    out: list[Path] = []
    for p in map(Path, paths):
        if (p / "metrics.mcap").exists():
            out.append(p)
        elif p.is_dir():
            out += [d for d in discover(p) if (d / "metrics.mcap").exists()]
    seen, uniq = set(), []
    for d in out:
        if d.resolve() not in seen:
            seen.add(d.resolve())
            uniq.append(d)
    return uniq


def load_run(path: Path) -> Run | None:
    """One run's test series from its MCAP record(s); None if it has no config yet."""
    from dacorl.metrics import adjusted_rand_index
    from dacorl.tracking.reader import read_run

    logging.getLogger("dacorl.tracking.reader").setLevel(logging.ERROR)  # running: truncated
    topics, meta = read_run(path)
    text = meta.get("config", {}).get("yaml")
    if not text:
        return None
    cfg = yaml.safe_load(text)
    tests = topics.get("/test", [])
    periods = {int(p["period"]): p for p in topics.get("/period", [])}
    k = [periods.get(int(t["period"]), {}).get("num_contexts", math.nan) for t in tests]
    values = {
        "R_ave": np.array([t["R_ave"] for t in tests], dtype=float),
        "R_bar_ave": np.array([t["R_bar_ave"] for t in tests], dtype=float),
        "forgetting": np.array(
            [math.nan if t.get("forgetting") is None else t["forgetting"] for t in tests],
            dtype=float,
        ),
        "K": np.array(k, dtype=float),
    }
    summary = (topics.get("/summary") or [None])[-1]
    started = [periods[p] for p in sorted(periods)]
    ari = math.nan
    if started and all(p.get("true_context") is not None for p in started):
        ari = adjusted_rand_index(
            [p["true_context"] for p in started], [p["context"] for p in started]
        )
    eps = topics.get("/episodes") or []
    return Run(
        path=path,
        config=cfg,
        method=str(cfg["method"]["name"]),
        seed=int(cfg["seed"]),
        finished=summary is not None,
        gi=np.array([t["global_iteration"] for t in tests], dtype=np.int64),
        values=values,
        summary=summary,
        episodes=eps[-1] if eps else None,
        extras={
            "ari": ari,
            "K": k[-1] if k else math.nan,
            "periods": len(started),
            "tests": len(tests),
            "num_tasks": int(_flat(cfg).get("tasks.num_tasks", 0) or 0),
        },
    )


def label_runs(runs: list[Run]) -> None:
    """``run.label``: the method name, plus the config keys that tell apart groups of runs
    sharing it."""

    def identity(r: Run) -> dict:
        return {
            k: v
            for k, v in _flat(r.config).items()
            if not k.startswith(_IGNORED) and "dir" not in k
        }

    by_method: dict[str, list[Run]] = {}
    for r in runs:
        by_method.setdefault(r.method, []).append(r)
    for method, rs in by_method.items():
        ids = [identity(r) for r in rs]
        keys = sorted({k for d in ids for k in d})
        differ = [k for k in keys if len({repr(d.get(k)) for d in ids}) > 1]
        shown = [k for k in _LABEL_KEYS if k in differ]

        for k in differ:
            if _distinct(ids, shown):
                break
            if k not in shown:
                shown.append(k)
        for r, d in zip(rs, ids, strict=True):
            extra = ", ".join(
                f"{k.split('.')[0] if k.endswith('.name') else k}={d.get(k)}" for k in shown
            )
            r.label = f"{method} ({extra})" if extra else method


def _distinct(ids: list[dict], keys: list[str]) -> bool:
    """Whether ``keys`` tell apart every distinct config of ``ids``."""
    return len({tuple(repr(d.get(k)) for k in keys) for d in ids}) == len(
        {tuple(sorted((k, repr(v)) for k, v in d.items())) for d in ids}
    )


def _slug(s: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.=-]+", "_", s).strip("_")
