"""Aggregate metrics (analysis/aggregate.py, rliable): normalisation, estimates, determinism."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from analysis import aggregate as agg
from analysis.select import Context

NAV = ("navigation_type1", "navigation_type2", "navigation_type3")
DEFAULTS = {
    e: {"context": {"alpha": 0.5, "sigma": 0.1}, "tasks": {"seed": 0, "num_tasks": 50}} for e in NAV
}


def _ctx(level: dict[str, float], seeds=range(5), skip=()):
    rng = np.random.default_rng(0)
    rows = []
    for e_i, e in enumerate(NAV):
        for m, mu in level.items():
            if (m, e) in skip:
                continue
            for s in seeds:
                rows.append(
                    {
                        "path": f"{e}/{m}/{s}",
                        "env": e,
                        "method": m,
                        "seed": s,
                        "tasks_seed": 0,
                        "protocol": "paper",
                        "head_init": "nearest_head",
                        "alpha": 0.5,
                        "partial": False,
                        "num_tasks": 50,
                        "R_bar_ave": -10.0 * (e_i + 1) + mu + rng.normal(0, 0.3),
                    }
                )
    return Context(runs=pd.DataFrame(rows), defaults=DEFAULTS, intervals={})


def test_probability_of_improvement_is_rliables():
    _, metrics = agg.rliable()
    rng = np.random.default_rng(1)
    for _ in range(20):
        x, y = rng.normal(size=(5, 3)), rng.normal(size=(4, 3))
        y[0, 1] = x[2, 1]  # a tie counts one half
        assert agg.poi(x, y) == pytest.approx(metrics.probability_of_improvement(x, y))
    assert agg.poi(x, x) == pytest.approx(0.5)


def test_the_fast_iqm_and_score_distribution_are_rliables_bit_for_bit():
    """The published figures and aggregate tables are compared byte for byte, so the fast
    versions must give rliable's floats exactly, ties and all sizes included."""
    library, metrics = agg.rliable()
    rng = np.random.default_rng(2)
    for runs, envs in [(1, 1), (2, 3), (3, 3), (5, 3), (7, 2), (5, 1)]:
        for _ in range(10):
            s = np.round(rng.normal(0.5, 0.6, size=(runs, envs)), 1)  # rounding makes ties
            assert agg.iqm(s) == metrics.aggregate_iqm(s)
            got = agg.score_distribution(s, agg.TAUS)
            want = library.score_distributions(s, agg.TAUS)
            assert got.shape == want.shape and np.array_equal(got, want)
    s = np.array([[0.0, 1.0], [0.5, 1.5]])
    assert agg.score_distribution(s, np.array([-1.0, 0.0, 1.0, 2.0])).tolist() == [
        1.0,
        0.75,  # 0.0 is not above 0.0
        0.25,
        0.0,
    ]
    assert agg.iqm(np.array([[0.0, 10.0], [1.0, 2.0]])) == 1.5  # the middle two of four


def test_scores_are_scaled_by_the_methods_not_told_the_labels():
    ctx = _ctx({"naive": 0.0, "cdkd": 4.0, "dacorl": 8.0, "oracle": 30.0})
    fam = agg.family(ctx, "navigation", "Navigation", NAV, reps=200)
    # 0 and 1 are Naive's and DaCoRL's means; the Oracle is scored on that scale, far above 1
    assert fam.envs == NAV
    for e in NAV:
        lo, hi = fam.scale[e]
        assert hi - lo == pytest.approx(8.0, abs=1.0)
    assert fam.point["naive"][1] == pytest.approx(0.0, abs=1e-9)
    assert fam.point["dacorl"][1] == pytest.approx(1.0, abs=1e-9)
    assert fam.point["oracle"][0] > 3
    iq_lo, iq_hi = fam.interval["dacorl"][0]
    assert iq_lo <= fam.point["dacorl"][0] <= iq_hi
    p, lo, hi = fam.poi["naive"]
    assert p == 1.0 and lo == hi == 1.0
    assert fam.poi["oracle"][0] == 0.0
    assert fam.n_runs["dacorl"] == 15 and fam.seeds["dacorl"] == [0, 1, 2, 3, 4]


def test_a_method_without_runs_on_an_env_is_left_out_and_the_bootstrap_is_repeatable():
    ctx = _ctx({"naive": 0.0, "cdkd": 4.0, "dacorl": 8.0}, skip={("cdkd", "navigation_type2")})
    state = np.random.get_state()
    one = agg.family(ctx, "navigation", "Navigation", NAV, reps=200)
    two = agg.family(ctx, "navigation", "Navigation", NAV, reps=200)
    after = np.random.get_state()
    assert one.interval == two.interval and one.poi == two.poi
    assert np.array_equal(state[1], after[1])  # numpy's global generator is put back
    assert "cdkd" not in one.scores and one.left_out["cdkd"] == "no runs on Type II"
    md = agg.to_markdown([one])
    assert "| CDKD | - | no runs on Type II |" in md and "P(DaCoRL > method)" in md
    assert agg.to_csv([one]).count("\n") == 1 + len(agg.METHODS)


def test_no_runs_no_aggregate():
    ctx = Context(
        runs=pd.DataFrame(
            columns=[
                "path",
                "env",
                "method",
                "seed",
                "tasks_seed",
                "protocol",
                "head_init",
                "alpha",
                "partial",
                "R_bar_ave",
            ]
        ),
        defaults=DEFAULTS,
        intervals={},
    )
    fam = agg.family(ctx, "navigation", "Navigation", NAV, reps=50)
    assert not fam.scores and set(fam.left_out.values()) == {"no runs"}
    assert "no runs" in agg.to_markdown([fam])
