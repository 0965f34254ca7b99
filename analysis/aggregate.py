"""Aggregate metrics over envs and seeds, as the field now reports them (the ``rliable``
library, Agarwal et al., NeurIPS 2021): ``aggregate.{md,csv,tex}`` and, in the figures,
``performance_profile`` and ``aggregate_intervals``.

For each family of envs (navigation: Table I; MuJoCo: Table II) and each method, over all its
(env x seed) runs of the main comparison:

- **normalised score**: per env, R̄_ave mapped linearly so that 0 is the lowest and 1 the
  highest *per-method mean* among the methods that are not told the labels (the Oracle is left
  out of the scale, as the paper leaves it out of "best"; it is scored on the same scale and
  may exceed 1). Why: R̄_ave has different units in each env (navigation: distances summed
  over 100 steps; MuJoCo: alive bonus minus velocity error), the runs record no random-policy
  or expert return to anchor a scale on, and the score must read run results only, never the
  generating labels. It is relative: 1 means "as good as the best of the compared methods'
  means in that env", so the aggregates rank methods, they do not say how good any is;
- **IQM** (the mean of the middle 50% of all runs' scores) and the **mean**, with 95%
  stratified-bootstrap percentile intervals (runs resampled within each env);
- **P(DaCoRL > X)**, the probability of improvement (per env, the chance that a random run of
  DaCoRL beats one of X, averaged over envs), with its bootstrap interval;
- the **performance profile**: the fraction of runs whose score exceeds tau, with bands.

A method enters a family only with runs on every env of it (the bootstrap stratifies by env);
seeds are those it has on every env. These are descriptions of the runs at the tables'
protocol, not verdicts: the claims ledger makes those.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from analysis.aggregate_writers import CSV_COLUMNS, to_csv, to_latex, to_markdown
from analysis.rliable_bootstrap import (
    LEVEL,
    REPS,
    SEED,
    _seeded,
    iqm,
    poi,
    rliable,
    score_distribution,
)
from analysis.select import Context
from analysis.style import BASELINES, ENV_LABELS, METHODS, MUJOCO, NAVIGATION

__all__ = [
    "CSV_COLUMNS",
    "FAMILIES",
    "LEVEL",
    "METHODS",
    "REPS",
    "SEED",
    "TAUS",
    "Family",
    "build",
    "family",
    "iqm",
    "poi",
    "profiles",
    "replace_missing",
    "rliable",
    "score_distribution",
    "to_csv",
    "to_latex",
    "to_markdown",
    "write_aggregate",
]

FAMILIES = (
    ("navigation", "Navigation (Table I)", NAVIGATION),
    ("mujoco", "MuJoCo (Table II)", MUJOCO),
)
TAUS = np.linspace(-0.5, 1.5, 81)  # the performance profile's thresholds
METRIC = "R_bar_ave"


@dataclass
class Family:
    key: str
    title: str
    envs: tuple[str, ...]  # the envs scored (those with a scale)
    protocol: str
    scale: dict[str, tuple[float, float]]  # env -> (score 0, score 1) in R_bar_ave
    scores: dict[str, np.ndarray]  # method -> (seeds x envs) normalised scores
    seeds: dict[str, list[int]]
    left_out: dict[str, str]  # method -> why it is not aggregated
    point: dict[str, tuple[float, float]] = field(default_factory=dict)  # (IQM, mean)
    interval: dict[str, tuple[tuple[float, float], tuple[float, float]]] = field(
        default_factory=dict
    )
    poi: dict[str, tuple[float, float, float]] = field(default_factory=dict)  # vs DaCoRL

    @property
    def n_runs(self) -> dict[str, int]:
        return {m: int(s.size) for m, s in self.scores.items()}


def _per_seed(runs: pd.DataFrame, env: str, method: str) -> dict[int, float]:
    r = runs[(runs["env"] == env) & (runs["method"] == method) & runs[METRIC].notna()]
    return {int(s): float(g[METRIC].mean()) for s, g in r.groupby("seed")}


def family(ctx: Context, key: str, title: str, envs, reps: int = REPS) -> Family:
    runs, protocol = replace_missing(ctx).main_runs(envs)
    scale, scored = {}, []
    for e in envs if not runs.empty else ():
        means = [np.mean(list(v.values())) for m in BASELINES if (v := _per_seed(runs, e, m))]
        if len(means) >= 2 and max(means) > min(means):
            scale[e] = (float(min(means)), float(max(means)))
            scored.append(e)
    fam = Family(key, title, tuple(scored), protocol, scale, {}, {}, {})
    if runs.empty or not scored:
        why = "no runs" if runs.empty else "fewer than two methods with runs on any env"
        fam.left_out = dict.fromkeys(METHODS, why)
        return fam
    for m in METHODS:
        by_env = {e: _per_seed(runs, e, m) for e in scored}
        missing = [ENV_LABELS[e] for e, v in by_env.items() if not v]
        if missing:
            fam.left_out[m] = "no runs on " + ", ".join(missing)
            continue
        seeds = sorted(set.intersection(*(set(v) for v in by_env.values())))
        if not seeds:
            fam.left_out[m] = "no seed with runs on every env"
            continue
        lo_hi = [scale[e] for e in scored]
        fam.scores[m] = np.array(
            [
                [(by_env[e][s] - lo) / (hi - lo) for e, (lo, hi) in zip(scored, lo_hi, strict=True)]
                for s in seeds
            ]
        )
        fam.seeds[m] = seeds
    _estimate(fam, reps)
    return fam


def replace_missing(ctx: Context) -> Context:
    """The context with its own record of missing cells (the tables record theirs)."""
    from dataclasses import replace

    return replace(ctx, missing={})


def _estimate(fam: Family, reps: int) -> None:
    if not fam.scores:
        return
    library, metrics = rliable()

    def iqm_mean(s):
        return np.array([iqm(s), metrics.aggregate_mean(s)])

    with _seeded():
        point, ci = library.get_interval_estimates(
            fam.scores, iqm_mean, reps=reps, confidence_interval_size=LEVEL
        )
    for m in fam.scores:
        fam.point[m] = (float(point[m][0]), float(point[m][1]))
        fam.interval[m] = (
            (float(ci[m][0][0]), float(ci[m][1][0])),
            (float(ci[m][0][1]), float(ci[m][1][1])),
        )
    if "dacorl" not in fam.scores:
        return
    pairs = {m: [fam.scores["dacorl"], fam.scores[m]] for m in fam.scores if m != "dacorl"}
    with _seeded():
        point, ci = library.get_interval_estimates(
            pairs, poi, reps=reps, confidence_interval_size=LEVEL
        )
    for m in pairs:
        fam.poi[m] = (float(point[m]), float(ci[m][0][0]), float(ci[m][1][0]))


def profiles(fam: Family, reps: int = REPS):
    """The performance profile (score distribution) of each method, with its bands."""
    if not fam.scores:
        return {}, {}
    library, _ = rliable()
    with _seeded():
        return library.create_performance_profile(
            fam.scores, TAUS, custom_profile_func=score_distribution, reps=reps
        )


def build(ctx: Context, reps: int = REPS) -> list[Family]:
    return [family(ctx, k, t, envs, reps) for k, t, envs in FAMILIES]


def write_aggregate(ctx: Context, out) -> list:
    fams = build(ctx)
    files = {
        "aggregate.md": to_markdown(fams),
        "aggregate.csv": to_csv(fams),
        "aggregate.tex": to_latex(fams),
    }
    for name, text in files.items():
        (out / name).write_text(text)
    return [out / n for n in files]
