"""What the aggregate bootstrap costs: rliable's own IQM and score distribution against the fast
equivalents in ``analysis.rliable_bootstrap``, side by side in one process, on scores of the
navigation family's shape (7 methods x 5 seeds x 3 envs), and whether their numbers are equal.

The bootstrap calls the statistic once per resample, so a Python or scipy call per resample
(and, for the profile, per threshold) is what its time is made of. ``bench_aggregate()``
returns the figures; ``python -m bench --aggregate`` prints them.
"""

from __future__ import annotations

import statistics
import time

import numpy as np


def _scores(seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {f"m{i}": rng.normal(0.2 * i, 0.3, size=(5, 3)) for i in range(7)}


def bench_aggregate(repeats: int = 3, reps: int = 2_000) -> dict:
    """Median seconds over ``repeats`` interleaved rounds of the performance profile's
    bootstrap and of the IQM/mean bootstrap, each with rliable's statistic and with ours, at
    ``reps`` resamples; ``equal`` says whether both gave the same floats."""
    from analysis.aggregate import TAUS
    from analysis.rliable_bootstrap import (
        _seeded,
        iqm,
        rliable,
        score_distribution,
    )

    library, metrics = rliable()
    scores = _scores()

    def profile(fast: bool):
        kw = {"custom_profile_func": score_distribution} if fast else {}
        with _seeded():
            return library.create_performance_profile(scores, TAUS, reps=reps, **kw)

    def estimate(fast: bool):
        first = iqm if fast else metrics.aggregate_iqm

        def stat(s):
            return np.array([first(s), metrics.aggregate_mean(s)])

        with _seeded():
            return library.get_interval_estimates(scores, stat, reps=reps)

    jobs = {"profile": profile, "iqm_mean": estimate}
    times: dict[str, list[float]] = {f"{k}_{w}": [] for k in jobs for w in ("rliable", "fast")}
    out: dict[str, object] = {}
    for _ in range(repeats):
        for k, job in jobs.items():
            for w in ("rliable", "fast"):
                t0 = time.perf_counter()
                out[f"{k}_{w}"] = job(w == "fast")
                times[f"{k}_{w}"].append(time.perf_counter() - t0)
    med = {k: statistics.median(v) for k, v in times.items()}
    equal = {
        k: all(
            np.array_equal(a[m], b[m])
            for a, b in zip(out[f"{k}_rliable"], out[f"{k}_fast"], strict=True)
            for m in scores
        )
        for k in jobs
    }
    return {
        "repeats": repeats,
        "reps": reps,
        "median_s": med,
        "speedup": {k: med[f"{k}_rliable"] / med[f"{k}_fast"] for k in jobs},
        "equal": equal,
    }


def print_aggregate(r: dict) -> None:
    print(f"aggregate bootstrap ({r['reps']} resamples, median of {r['repeats']}, seconds)")
    for k in r["speedup"]:
        m = r["median_s"]
        print(
            f"  {k:9s} rliable {m[f'{k}_rliable']:7.2f}  fast {m[f'{k}_fast']:6.2f}  "
            f"{r['speedup'][k]:5.1f}x  same numbers: {r['equal'][k]}"
        )
