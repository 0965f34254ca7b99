"""What logging costs: the records of one protocol=quick navigation run pushed through both
sinks (flushes included), side by side with the wall time of such a run.

The budget is 3% of the run. ``bench_logging()`` returns the figures; ``python -m bench
--logging`` prints them (``python -m bench.logging_cost [QUICK_WALL_S]``: the JSON alone).
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from dacorl.tracking.base import Sink, Tracker
from dacorl.tracking.mcap_sink import McapSink

BUDGET_PCT = 3.0


def quick_run_records(
    num_tasks: int = 50,
    iterations_per_task: int = 100,
    eval_every: int = 10,
    feature_dim: int = 4,
    seed: int = 0,
) -> Iterator[tuple[str | None, dict]]:
    """(topic, record) in the runner's order for a run of this shape; a ``None`` topic marks
    a ``tracker.flush()``. Shapes and types follow the runner (numpy arrays included)."""
    rng = np.random.default_rng(seed)
    centres = rng.normal(size=(4, feature_dim))
    cents: list[np.ndarray] = []
    t0 = time.perf_counter()
    r_ave: list[float] = []
    for period in range(num_tasks):
        yield from _period_start(rng, centres, cents, period, iterations_per_task)
        for it in range(iterations_per_task):
            gi = period * iterations_per_task + it + 1
            yield "/train", _train_record(rng, period, it, gi, t0)
            if (it + 1) % eval_every:
                continue
            yield "/test", _test_record(rng, period, it, gi, num_tasks, r_ave, t0)
            yield None, {}
    yield (
        "/summary",
        {
            "R_bar_ave": float(np.mean(r_ave)),
            "R_ave": r_ave,
            "num_contexts": 4,
            "iterations": num_tasks * iterations_per_task,
        },
    )


def _period_start(
    rng: np.random.Generator,
    centres: np.ndarray,
    cents: list[np.ndarray],
    period: int,
    iterations_per_task: int,
) -> Iterator[tuple[str, dict]]:
    """A period's ``/period`` record, and a ``/event`` when its context is new (``cents``: the
    contexts' centroids so far, appended to)."""
    feat = centres[period % 4] + 0.05 * rng.normal(size=centres.shape[1])
    new = period < 4
    if new:
        cents.append(feat)
    k = len(cents)
    yield (
        "/period",
        {
            "period": period,
            "context": period % 4,
            "true_context": period % 4,
            "new_context": new,
            "feature": feat,
            "task_params": rng.uniform(-0.5, 0.5, size=2),
            "num_contexts": k,
            "posterior": rng.dirichlet(np.ones(k + 1)).tolist(),
            "counts": [1.0] * k,
            "centroids": np.stack(cents).tolist(),
        },
    )
    if new:
        yield (
            "/event",
            {
                "global_iteration": period * iterations_per_task,
                "kind": "new_context",
                "text": f"context {k - 1}",
            },
        )


def _train_record(rng: np.random.Generator, period: int, it: int, gi: int, t0: float) -> dict:
    """The ``/train`` record of iteration ``it`` (0-based) of ``period``."""
    rec = {
        "global_iteration": gi,
        "period": period,
        "iteration": it + 1,
        "context": period % 4,
        "train_return": float(rng.normal(-50, 10)),
        "loss_rl": float(rng.normal()),
        "loss_total": float(rng.normal()),
        "grad_norm": float(rng.uniform()),
        "wall_time_s": time.perf_counter() - t0,
    }
    if period:
        rec["loss_distill"] = float(rng.uniform())
    return rec


def _test_record(
    rng: np.random.Generator,
    period: int,
    it: int,
    gi: int,
    num_tasks: int,
    r_ave: list[float],
    t0: float,
) -> dict:
    """The ``/test`` record after iteration ``it``; appends its R_ave to ``r_ave``."""
    returns = rng.normal(-50, 10, size=num_tasks)
    r_ave.append(float(returns.mean()))
    return {
        "global_iteration": gi,
        "period": period,
        "iteration": it + 1,
        "returns": returns,
        "policy_keys": rng.integers(0, 4, size=num_tasks),
        "R_ave": r_ave[-1],
        "R_bar_ave": float(np.mean(r_ave)),
        "forgetting": float(rng.normal()) if period else None,
        "wall_time_s": time.perf_counter() - t0,
    }


def _push(sinks: list[Sink], records: list) -> float:
    """Seconds to log, flush and close: what the runner pays for these sinks."""
    t = time.perf_counter()
    tracker = Tracker(sinks)
    tracker.metadata("versions", {"python": "3", "numpy": np.__version__})
    for topic, rec in records:
        if topic is None:
            tracker.flush()
        else:
            tracker.log(topic, rec)
    tracker.close()
    return time.perf_counter() - t


def _reduced_run_wall(scale: int) -> float:
    """Wall time of a real navigation run with 1/scale of quick's iterations (and tests),
    the rerun sink off; MCAP stays on (it is the smaller cost, measured separately)."""
    from hydra import compose, initialize_config_dir

    from dacorl.config import register_configs
    from dacorl.runner import run

    register_configs()
    conf = Path(__file__).resolve().parents[1] / "conf"
    ipt = 100 // scale
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        cfg = compose(
            "config",
            overrides=[
                "protocol=quick",
                f"protocol.iterations_per_task={ipt}",
                f"protocol.eval_every={ipt}",
                "tracking.rerun=false",
                "progress=false",
            ],
        )
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        run(cfg, tmp)
        return time.perf_counter() - t


def bench_logging(quick_run_wall_s: float | None = None, *, scale: int = 10) -> dict:
    """Cost of logging one protocol=quick navigation run (5,000 /train, 500 /test with 50
    returns, 50 /period records, a flush after every test) through MCAP and rerun, against
    the run's wall time: ``quick_run_wall_s`` if given, else ``scale`` times a real run with
    1/``scale`` of the iterations and tests (the same 50 tasks)."""
    from dacorl.tracking.rerun_sink import RerunSink

    records = list(quick_run_records())
    counts: dict[str, int] = {}
    for topic, _ in records:
        counts[topic or "flush"] = counts.get(topic or "flush", 0) + 1
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)

        def rerun_sink(name: str) -> RerunSink:
            # the PCA context map is the costlier of the two map spaces
            return RerunSink(
                d / name,
                name="bench",
                iterations_per_task=100,
                properties={"protocol": {"name": "quick"}},
                map_space="feature",
                logger=None,
            )

        # both first: it pays rerun's one-off start-up, as a real run does
        both_s = _push([McapSink(d / "both.mcap"), rerun_sink("both.rrd")], records)
        mcap_s = _push([McapSink(d / "metrics.mcap")], records)
        rerun_s = _push([rerun_sink("run.rrd")], records)
        mcap_bytes = (d / "metrics.mcap").stat().st_size
        rrd_bytes = (d / "run.rrd").stat().st_size
    source = "given"
    if quick_run_wall_s is None:
        quick_run_wall_s = scale * _reduced_run_wall(scale)
        source = f"{scale} x a navigation run with 1/{scale} of quick's iterations and tests"
    pct = 100 * both_s / quick_run_wall_s
    n_logged = sum(v for k, v in counts.items() if k != "flush")
    return {
        "records": counts,
        "both_sinks_s": both_s,
        "mcap_s": mcap_s,
        "rerun_s": rerun_s,
        "us_per_record_both": 1e6 * both_s / n_logged,
        "mcap_bytes": mcap_bytes,
        "rrd_bytes": rrd_bytes,
        "quick_run_wall_s": quick_run_wall_s,
        "quick_run_wall_source": source,
        "overhead_pct": pct,
        "budget_pct": BUDGET_PCT,
        "within_budget": pct <= BUDGET_PCT,
    }


if __name__ == "__main__":
    import json
    import sys

    given = float(sys.argv[1]) if len(sys.argv) > 1 else None
    print(json.dumps(bench_logging(given), indent=2))
