"""The small-n statistics of analysis/stats.py: coverage by simulation, and the tests' arithmetic.

The coverage figures are printed (``pytest -s``) and quoted in analysis/README.md.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as st

from analysis.stats import (
    Cell,
    holm,
    one_sample,
    paired,
    percentile_bootstrap,
    std_ratio,
    t_interval,
    welch,
)

REPS = 20_000  # the coverage's standard error is 0.15 percentage points at 95%
NOMINAL = 0.95


def _t_coverage(x: np.ndarray, mu: float) -> float:
    """Vectorised t intervals over the rows of ``x``; the fraction covering ``mu``."""
    n = x.shape[1]
    m, se = x.mean(axis=1), x.std(axis=1, ddof=1) / math.sqrt(n)
    q = st.t.ppf(0.975, n - 1)
    return float(np.mean((m - q * se <= mu) & (mu <= m + q * se)))


@pytest.mark.parametrize("n", [3, 4, 5])
def test_the_cell_interval_covers_the_true_mean_at_small_n(n):
    """Normal runs (mean -20, sd 1.5, the scale of Table I): coverage within 2 points of 95%."""
    rng = np.random.default_rng(n)
    x = rng.normal(-20.0, 1.5, size=(REPS, n))
    cov = _t_coverage(x, -20.0)
    print(f"t interval, normal, n={n}: coverage {100 * cov:.1f}%")
    assert abs(cov - NOMINAL) < 0.02
    # the vectorised interval is the one the tables print
    lo, hi = Cell(tuple(x[0]), tuple(range(n))).ci95()
    assert (lo, hi) == pytest.approx(t_interval(x[0]))
    assert lo < x[0].mean() < hi


def test_the_percentile_bootstrap_the_tables_used_covers_far_less():
    """Why the tables changed: at n = 3-5 the percentile bootstrap interval is too narrow."""
    rng = np.random.default_rng(1)
    for n, below in ((3, 0.80), (5, 0.90)):
        x = rng.normal(0.0, 1.0, size=(2_000, n))
        cov = np.mean(
            [lo <= 0 <= hi for lo, hi in (percentile_bootstrap(r, samples=2_000) for r in x)]
        )
        print(f"percentile bootstrap, normal, n={n}: coverage {100 * cov:.1f}%")
        assert cov < below


def test_skewed_runs_cover_somewhat_less_and_the_report_says_so():
    """Exponential runs (skewed): the t interval's coverage at n = 5, a documented limit."""
    rng = np.random.default_rng(2)
    cov = _t_coverage(rng.exponential(1.0, size=(REPS, 5)), 1.0)
    print(f"t interval, exponential, n=5: coverage {100 * cov:.1f}%")
    assert 0.85 < cov < NOMINAL


@pytest.mark.parametrize("na,nb,sb", [(5, 5, 1.0), (5, 5, 3.0), (3, 5, 2.0)])
def test_welch_difference_interval_coverage(na, nb, sb):
    rng = np.random.default_rng(na * 10 + nb)
    reps = 4_000
    hits = 0
    for _ in range(reps):
        e = welch(rng.normal(1.0, 1.0, na), rng.normal(0.0, sb, nb))
        hits += e.lo <= 1.0 <= e.hi
    cov = hits / reps
    print(f"Welch, n={na}/{nb}, sd 1/{sb}: coverage {100 * cov:.1f}%")
    # Welch-Satterthwaite is approximate: within 2 points at n = 5 per side
    assert abs(cov - NOMINAL) < (0.02 if na == nb == 5 else 0.03)


def test_paired_interval_coverage_at_five_pairs():
    rng = np.random.default_rng(7)
    reps, hits = 4_000, 0
    for _ in range(reps):
        seed_effect = rng.normal(0, 3.0, 5)  # shared by the pair: what pairing removes
        e = paired(seed_effect + 0.5 + rng.normal(0, 0.5, 5), seed_effect + rng.normal(0, 0.5, 5))
        hits += e.lo <= 0.5 <= e.hi
    cov = hits / reps
    print(f"paired t, 5 pairs: coverage {100 * cov:.1f}%")
    assert abs(cov - NOMINAL) < 0.02


def test_welch_and_paired_match_scipy():
    a, b = np.array([1.0, 2.5, 3.0, 2.2]), np.array([0.1, 0.4, 1.9])
    e = welch(a, b)
    ref = st.ttest_ind(a, b, equal_var=False)
    assert e.p == pytest.approx(ref.pvalue) and e.effect == pytest.approx(a.mean() - b.mean())
    assert e.lo < e.effect < e.hi
    x, y = np.array([1.0, 2.0, 4.0, 3.5]), np.array([0.5, 1.0, 2.0, 3.4])
    assert paired(x, y).p == pytest.approx(st.ttest_rel(x, y).pvalue)
    # a null other than 0 (non-inferiority): the test of a difference of -1
    assert welch(a, b, null=-1.0).p == pytest.approx(
        st.ttest_ind(a + 1.0, b, equal_var=False).pvalue
    )
    assert one_sample([4, 4, 5, 4], 4.0).p == pytest.approx(st.ttest_1samp([4, 4, 5, 4], 4).pvalue)
    # too few runs: an effect, no interval, no test
    e = welch([1.0], [2.0, 3.0])
    assert e.effect == -1.5 and math.isnan(e.lo) and math.isnan(e.p)


def test_std_ratio_f_interval():
    rng = np.random.default_rng(3)
    reps, hits = 4_000, 0
    for _ in range(reps):
        e = std_ratio(rng.normal(0, 1.0, 5), rng.normal(0, 2.0, 5))
        hits += e.lo <= 0.5 <= e.hi
    assert abs(hits / reps - NOMINAL) < 0.02
    e = std_ratio([1.0, 1.1, 0.9, 1.05, 0.95], [0.0, 3.0, -2.0, 4.0, 1.0])
    assert e.effect < 1 and e.hi < 1 and e.p < 0.05


def test_holm_adjustment():
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    # a comparison without runs counts in the planned family and stays untested
    got = holm([0.01, math.nan, 0.02])
    assert got[0] == pytest.approx(0.03) and math.isnan(got[1]) and got[2] == pytest.approx(0.04)
    assert holm([0.01], family_size=5) == pytest.approx([0.05])
    assert holm([0.6, 0.5]) == [1.0, 1.0]


def test_cell_spread_is_the_sample_std():
    c = Cell((1.0, 2.0, 3.0), (0, 1, 2))
    assert c.std == pytest.approx(1.0)
    assert math.isnan(Cell((4.0,), (0,)).std) and all(map(math.isnan, Cell((4.0,), (0,)).ci95()))
