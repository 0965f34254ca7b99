"""One run directory parsed: its config, its summary and its records as arrays
(:class:`RunRecord`, :func:`parse_run`).

A run directory holds ``metrics.mcap`` (the canonical record) and, once the run finished,
``summary.json`` (a cache of the ``/summary`` record). Runs may be partial: a crashed or killed
run has no summary and possibly a truncated or damaged MCAP; it is read for every record that
decodes, used for what it holds, and flagged. A summary that is not what
``dacorl/summary.py`` writes (:mod:`analysis.schema`) makes the run broken (:class:`BrokenRun`):
never taken for a finished run.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from analysis.departures import read_overrides
from analysis.schema import summary_problem
from dacorl.tracking.reader import (
    describe_gaps,
    join_part,
    mcap_parts,
    recover_mcap,
    resume_gaps,
)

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
    truncated: bool  # the MCAP lost records: ended without its footer, or damaged
    error: str | None  # why records were lost (the first loss in the file)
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
    overrides: list[str] | None = None  # its command-line overrides (None: not recorded)

    @property
    def finished(self) -> bool:
        return self.summary is not None

    @property
    def identity(self) -> str:
        """Hash of the resolved config: two runs with the same one computed the same thing."""
        cfg = {k: v for k, v in self.config.items() if k not in VOLATILE_KEYS}
        return hashlib.sha1(json.dumps(cfg, sort_keys=True, default=str).encode()).hexdigest()


#: the arrays of a :class:`RunRecord` (the rest of its fields are plain data)
ARRAY_FIELDS = (
    "test_gi",
    "test_period",
    "test_iteration",
    "r_ave",
    "test_returns",
    "train_period",
    "train_iteration",
    "train_return",
)


class UnreadableRun(ValueError):
    """A run directory with neither a config in its MCAP nor a summary (a run just started)."""


class BrokenRun(ValueError):
    """A run directory whose files cannot be trusted: a summary that is not valid JSON, not an
    object, or misses or mistypes a key ``dacorl/summary.py`` writes; a config that is not a
    mapping. Listed with the reason and skipped, never taken for a finished run."""


def _iter_mcap(path: Path):
    """(records by topic, metadata by name, truncated, error) of one record file, read by the
    platform's one MCAP reader (:func:`dacorl.tracking.reader.recover_mcap`): a killed run's
    file yields what it holds, a damaged one the records before and after the damage."""
    rec = recover_mcap(path)
    return rec.topics, rec.metadata, not rec.complete, rec.raw_error


def _arr(records: list[dict], key: str, dtype=float) -> np.ndarray:
    return np.array([r.get(key, math.nan) for r in records], dtype=dtype)


def _config_from_summary(s: dict) -> dict:
    # A run without a readable MCAP: rebuild the identifying part of the config. The task
    # count is that of the true contexts (one per task) and the summary's iterations are
    # num_tasks * iterations_per_task (dacorl/summary.py).
    n = len(s.get("true_contexts") or []) or None
    ipt = s.get("iterations") // n if n and isinstance(s.get("iterations"), int) else None
    return {
        "env": {"name": s.get("env")},
        "method": {"name": s.get("method")},
        "seed": s.get("seed"),
        "tasks": {"seed": s.get("tasks_seed"), "num_tasks": n},
        "protocol": {"name": s.get("protocol"), "iterations_per_task": ipt},
        "head_init": {"name": s.get("head_init")},
        "context": {"alpha": s.get("alpha"), "sigma": s.get("sigma")},
    }


def _read_parts(run_dir: Path) -> tuple[dict, dict, bool, str | None]:
    """(records by topic, metadata, truncated, error) of metrics.mcap and, for a resumed run,
    metrics.part1.mcap, ... joined as ``read_run`` joins them. Only the last part's state
    (truncated or not) matters: an earlier killed part is superseded. Parts that leave a hole
    (an earlier part lost records its checkpoint had counted) are a :class:`BrokenRun`."""
    topics: dict[str, list[dict]] = {}
    meta: dict[str, dict] = {}
    truncated, error = False, None
    for part in mcap_parts(run_dir) if (run_dir / MCAP_NAME).exists() else []:
        p_topics, p_meta, truncated, error = _iter_mcap(part)
        if gaps := resume_gaps({t: len(r) for t, r in topics.items()}, p_meta):
            raise BrokenRun(f"{part.name}: {describe_gaps(gaps)}")
        topics = join_part(topics, meta, p_topics, p_meta)
    return topics, meta, truncated, error


def _checked(summary, where: str) -> dict:
    problem = summary_problem(summary)
    if problem is not None:
        raise BrokenRun(f"{where}: {problem}")
    return summary


def _summary_json(path: Path) -> dict | None:
    """summary.json, checked against the schema; None when there is none."""
    if not path.exists():
        return None
    try:
        summary = json.loads(path.read_text())
    except (OSError, ValueError) as e:  # UnicodeDecodeError is a ValueError
        raise BrokenRun(f"{SUMMARY_NAME}: not valid JSON ({type(e).__name__}: {e})") from None
    return _checked(summary, SUMMARY_NAME)


def _config(meta: dict, summary: dict | None, rel: str) -> dict:
    if "config" in meta:
        config = yaml.safe_load(meta["config"].get("yaml", ""))
        if not isinstance(config, dict):
            raise BrokenRun(f"{MCAP_NAME}: the config metadata is not a mapping")
        return config
    if summary is not None:
        return _config_from_summary(summary)
    raise UnreadableRun(f"{rel}: neither a readable config in {MCAP_NAME} nor {SUMMARY_NAME}")


def _test_returns(tests: list[dict]) -> np.ndarray:
    returns = [r.get("returns") or [] for r in tests]
    width = max((len(x) for x in returns), default=0)
    ret = np.full((len(returns), width), np.nan)
    for i, x in enumerate(returns):
        ret[i, : len(x)] = x
    return ret


def parse_run(run_dir: Path, rel: str) -> RunRecord:
    """Parse one run directory (no cache). Raises :class:`UnreadableRun` for a run that has
    recorded nothing yet and :class:`BrokenRun` for one whose summary or config is unusable."""
    has_mcap = (run_dir / MCAP_NAME).exists()
    topics, meta, truncated, error = _read_parts(run_dir)
    summary = None
    if topics.get("/summary"):
        summary = _checked(topics["/summary"][-1], f"{MCAP_NAME}: the /summary record")
        if error is None or error.startswith("EndOfFile"):
            # the /summary record is the run's last message and was flushed: a kill before
            # the writer closed cost only the footer (the index), none of the data
            truncated = False
    else:
        summary = _summary_json(run_dir / SUMMARY_NAME)
    config = _config(meta, summary, rel)
    tests, train, periods = (
        topics.get("/test", []),
        topics.get("/train", []),
        topics.get("/period", []),
    )
    if not tests and summary is not None and not has_mcap:
        # summary-only run: its R_ave curve is all there is
        tests = [
            {"global_iteration": g, "R_ave": r, "period": -1, "iteration": -1}
            for g, r in zip(summary["eval_iterations"], summary["R_ave"], strict=False)
        ]
    return RunRecord(
        path=rel,
        config=config,
        summary=summary,
        has_mcap=has_mcap,
        truncated=bool(has_mcap and truncated),
        error=error,
        test_gi=_arr(tests, "global_iteration", int),
        test_period=_arr(tests, "period", int),
        test_iteration=_arr(tests, "iteration", int),
        r_ave=_arr(tests, "R_ave"),
        test_returns=_test_returns(tests),
        train_period=_arr(train, "period", int),
        train_iteration=_arr(train, "iteration", int),
        train_return=_arr(train, "train_return"),
        contexts=[int(p["context"]) for p in periods],
        true_contexts=[int(p["true_context"]) for p in periods],
        num_contexts=[int(p.get("num_contexts", 1)) for p in periods],
        overrides=read_overrides(run_dir, meta),
    )
