"""The claim checks of analysis/claims.py: difference intervals and verdicts."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from analysis.claims import build_claims, diff_ci, verdict
from analysis.select import Context


def test_difference_interval_and_verdicts():
    d, lo, hi = diff_ci([1.0, 2.0, 3.0], [10.0, 11.0, 12.0])
    assert d == -9.0 and lo < d < hi < 0
    assert verdict(lo, hi, -1.0) == "holds"
    assert verdict(lo, hi, 1.0) == "opposite"
    d, lo, hi = diff_ci([1.0, 5.0, 9.0], [4.0, 5.0, 6.0])
    assert lo < 0 < hi and verdict(lo, hi, 1.0) == "unresolved"
    d, lo, hi = diff_ci([1.0], [2.0, 3.0])  # one seed: no interval
    assert d == -1.5 and math.isnan(lo) and verdict(lo, hi, 1.0) == "unresolved"
    # the interval is the percentile bootstrap of the difference of resampled means
    a, b = np.arange(5.0), np.arange(5.0) + 1
    _, lo, hi = diff_ci(a, b)
    assert -3.0 < lo < -1.0 < hi < 1.0


def _runs(rows):
    base = {"tasks_seed": 0, "protocol": "quick", "head_init": "nearest_head", "alpha": 0.5,
            "partial": False, "forgetting": 0.0, "initial_performance": 0.0,
            "generalization": 0.0, "train_return_first100": 0.0, "num_contexts": 4}
    return pd.DataFrame([{**base, **r} for r in rows])


def test_claims_compare_dacorl_with_each_rival_on_the_main_runs():
    rows = []
    for s in range(3):
        rows.append({"path": f"d{s}", "env": "navigation_type1", "method": "dacorl", "seed": s,
                     "R_bar_ave": -10.0 - s * 0.1})
        rows.append({"path": f"n{s}", "env": "navigation_type1", "method": "naive", "seed": s,
                     "R_bar_ave": -20.0 - s * 0.1})
        rows.append({"path": f"o{s}", "env": "navigation_type1", "method": "oracle",
                     "seed": s, "R_bar_ave": -5.0 - s * 0.1})
    defaults = {"navigation_type1": {"context": {"alpha": 0.5}, "tasks": {"seed": 0}}}
    ctx = Context(runs=_runs(rows), defaults=defaults, intervals={})
    pv = {"table1": {"dacorl": {"navigation_type1": [-11.93, 0.43]},
                     "naive": {"navigation_type1": [-20.44, 1.07]},
                     "oracle": {"navigation_type1": [-12.79, 0.26]}}}
    got = {(r["metric"], r["env"], r["b"]): r for r in build_claims(ctx, pv)}
    naive = got[("R_bar_ave", "navigation_type1", "naive")]
    assert naive["diff"] == pytest.approx(10.0)
    assert naive["verdict"] == "holds" and naive["n_a"] == 3
    assert naive["paper_diff"] == pytest.approx(-11.93 + 20.44)
    oracle = got[("R_bar_ave", "navigation_type1", "oracle")]
    assert oracle["verdict"] == "opposite"  # the paper has DaCoRL above its Oracle
    assert got[("R_bar_ave", "navigation_type2", "naive")]["verdict"] == "missing"


def test_table3_claims_group_runs_by_the_k_they_ended_with():
    rows = []
    for s in range(3):  # K_T 1 at a small alpha, 4 at the default, 6 and 7 pooled as "5-8"
        rows.append({"path": f"k1{s}", "env": "navigation_type1", "method": "dacorl",
                     "seed": s, "alpha": 0.0, "num_contexts": 1, "R_bar_ave": -30.0 - s})
        rows.append({"path": f"k4{s}", "env": "navigation_type1", "method": "dacorl",
                     "seed": s, "alpha": 0.5, "num_contexts": 4, "R_bar_ave": -15.0 - s / 100})
        rows.append({"path": f"k6{s}", "env": "navigation_type1", "method": "dacorl",
                     "seed": s, "alpha": 0.8, "num_contexts": 6 + s % 2,
                     "R_bar_ave": -15.5 - s / 100})
    defaults = {"navigation_type1": {"context": {"alpha": 0.5}, "tasks": {"seed": 0}}}
    ctx = Context(runs=_runs(rows), defaults=defaults, intervals={})
    pv = {"table3": {"1": {"navigation_type1": [-22.86, 1.1]},
                     "4": {"navigation_type1": [-12.89, 0.3]},
                     "5": {"navigation_type1": [-11.93, 0.43]},
                     "8": {"navigation_type1": [-11.48, 0.19]}}}
    got = {(r["env"], r["a"], r["b"]): r for r in build_claims(ctx, pv)
           if r["claim"].endswith("(Table III)")}
    rise = got[("navigation_type1", "K_T 4", "K_T 1")]
    assert rise["diff"] == pytest.approx(15.99) and rise["verdict"] == "holds"
    assert rise["paper_diff"] == pytest.approx(-12.89 + 22.86)
    beyond = got[("navigation_type1", "K_T 5-8", "K_T 4")]
    assert beyond["n_a"] == 3 and beyond["diff"] == pytest.approx(-0.5)
    # the paper's 5-8 is the mean of its printed rows above 4 (here 5 and 8)
    assert beyond["paper_diff"] == pytest.approx((-11.93 - 11.48) / 2 + 12.89)
    assert beyond["verdict"] == "opposite"  # ours is below K_T 4 on every resample
    assert got[("navigation_type1", "K_T 4", "K_T 2")]["verdict"] == "missing"


def test_alphas_that_formed_the_same_contexts_count_once():
    # seed 0 at three alphas that all ended with K_T 8 and the same result: one experiment
    rows = [{"path": f"a{a}", "env": "navigation_type1", "method": "dacorl", "seed": 0,
             "alpha": a, "num_contexts": 8, "R_bar_ave": -17.82} for a in (0.804, 0.772, 0.778)]
    rows.append({"path": "b", "env": "navigation_type1", "method": "dacorl", "seed": 1,
                 "alpha": 0.772, "num_contexts": 8, "R_bar_ave": -17.82})  # another seed
    rows.append({"path": "c", "env": "navigation_type1", "method": "dacorl", "seed": 0,
                 "alpha": 0.9, "num_contexts": 8, "R_bar_ave": -18.0})  # other contexts
    defaults = {"navigation_type1": {"context": {"alpha": 0.5}, "tasks": {"seed": 0}}}
    runs, _ = Context(runs=_runs(rows), defaults=defaults, intervals={}).contexts_runs(
        ["navigation_type1"])
    assert sorted(runs["path"]) == ["a0.772", "b", "c"]
