"""Across-seed statistics: one table cell, and the comparisons of the claims ledger.

The paper's tables hold 5 runs per cell, ours 1-5, so every choice here is made for small n:

- **spread**: the sample standard deviation (ddof 1), said so on every table;
- **a cell's interval**: the Student t interval of the mean, mean +- t(0.975, n - 1) s / sqrt(n).
  It is exact when the runs are normal; ``tests/test_stats.py`` checks by simulation that it
  covers the true mean within 2 percentage points of 95% at n = 3, 4, 5, and shows that the
  percentile bootstrap it replaced covers far less (about 85% at n = 5, 75% at n = 3);
- **a difference of two methods' means**: Welch's t (unequal variances, Welch-Satterthwaite
  degrees of freedom), or the paired t over the seeds two runs share when the pairing is
  justified (the ledger says which, per claim);
- **a ratio of standard deviations**: the F interval (exact under normality);
- **several comparisons**: Holm's step-down adjustment within a family.

A cell of one run has no interval (NaN): one seed says nothing about the spread.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats as _st

#: the percentile bootstrap of the mean (kept for analysis/compare/'s bands and for the
#: coverage test that shows why the tables no longer use it)
BOOTSTRAP_SAMPLES = 10_000
BOOTSTRAP_SEED = 0  # fixed: the tables are byte-for-byte reproducible
LEVEL = 0.95
ALPHA = 1 - LEVEL  # the ledger's significance level, after Holm's adjustment
INTERVAL = "Student t interval of the mean"
STD = "sample std (ddof 1)"


def sample_std(x) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.std(x, ddof=1)) if len(x) > 1 else math.nan


def t_interval(x, level: float = LEVEL) -> tuple[float, float]:
    """The Student t interval of the mean of ``x``; NaN with fewer than two values."""
    x = np.asarray(x, dtype=float)
    n = len(x)
    if n < 2:
        return math.nan, math.nan
    m, se = float(x.mean()), float(np.std(x, ddof=1)) / math.sqrt(n)
    h = float(_st.t.ppf(0.5 + level / 2, n - 1)) * se
    return m - h, m + h


def percentile_bootstrap(
    x, level: float = LEVEL, samples: int = BOOTSTRAP_SAMPLES, seed: int = BOOTSTRAP_SEED
) -> tuple[float, float]:
    """The percentile bootstrap interval of the mean (resampling runs)."""
    x = np.asarray(x, dtype=float)
    if len(x) < 2:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, len(x), size=(samples, len(x)))].mean(axis=1)
    lo, hi = np.percentile(means, [50 * (1 - level), 50 * (1 + level)])
    return float(lo), float(hi)


@dataclass(frozen=True)
class Cell:
    """Mean and spread of one metric over the runs (seeds) of a cell."""

    values: tuple[float, ...]
    seeds: tuple[int, ...]
    partial: int = 0  # how many of the runs are partial (no summary or truncated record)
    partial_paths: tuple[str, ...] = ()

    @property
    def n(self) -> int:
        return len(self.values)

    @property
    def mean(self) -> float:
        return float(np.mean(self.values)) if self.values else math.nan

    @property
    def std(self) -> float:
        """The sample standard deviation (ddof 1); NaN for one run."""
        return sample_std(self.values)

    def ci95(self) -> tuple[float, float]:
        """The 95% Student t interval of the mean over seeds; NaN for fewer than two runs."""
        return t_interval(self.values)


def make_cell(values, seeds, partial_flags, paths) -> Cell:
    """A cell from parallel sequences, dropping NaN values (a metric the run never reached)."""
    keep = [
        (float(v), int(s), bool(p), str(q))
        for v, s, p, q in zip(values, seeds, partial_flags, paths, strict=True)
        if v is not None and not math.isnan(float(v))
    ]
    keep.sort(key=lambda t: (t[1], t[3]))
    return Cell(
        tuple(k[0] for k in keep),
        tuple(k[1] for k in keep),
        sum(k[2] for k in keep),
        tuple(sorted(k[3] for k in keep if k[2])),
    )


# -- comparisons --------------------------------------------------------------------------------
@dataclass(frozen=True)
class Estimate:
    """An effect with its 95% interval and the two-sided p-value of ``effect == null``.

    ``p`` is NaN when there is no test (too few runs, or no spread at all)."""

    effect: float
    lo: float
    hi: float
    p: float
    df: float
    method: str  # "Welch t", "paired t (n pairs)", "F", "t", "-"
    n_a: int
    n_b: int


def _nan_estimate(effect: float, method: str, n_a: int, n_b: int) -> Estimate:
    return Estimate(effect, math.nan, math.nan, math.nan, math.nan, method, n_a, n_b)


def _t_test(effect: float, se: float, df: float, null: float, level: float):
    if not se > 0 or not df > 0:
        return math.nan, math.nan, math.nan
    q = float(_st.t.ppf(0.5 + level / 2, df))
    p = float(2 * _st.t.sf(abs(effect - null) / se, df))
    return effect - q * se, effect + q * se, p


def welch(a, b, null: float = 0.0, level: float = LEVEL) -> Estimate:
    """mean(a) - mean(b): Welch's t interval and the two-sided p-value of a difference of
    ``null``; no test with fewer than two runs on a side."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    na, nb = len(a), len(b)
    d = float(a.mean() - b.mean()) if na and nb else math.nan
    if na < 2 or nb < 2:
        return _nan_estimate(d, "-", na, nb)
    va, vb = a.var(ddof=1) / na, b.var(ddof=1) / nb
    se = math.sqrt(va + vb)
    if se == 0:
        return _nan_estimate(d, "Welch t", na, nb)
    df = (va + vb) ** 2 / (va**2 / (na - 1) + vb**2 / (nb - 1))
    lo, hi, p = _t_test(d, se, df, null, level)
    return Estimate(d, lo, hi, p, float(df), "Welch t", na, nb)


def paired(a, b, null: float = 0.0, level: float = LEVEL) -> Estimate:
    """mean(a - b) over pairs (the same seed): the paired t interval and p-value."""
    d = np.asarray(a, float) - np.asarray(b, float)
    n = len(d)
    eff = float(d.mean()) if n else math.nan
    if n < 2:
        return _nan_estimate(eff, "-", n, n)
    se = float(d.std(ddof=1)) / math.sqrt(n)
    if se == 0:
        return _nan_estimate(eff, f"paired t ({n} pairs)", n, n)
    lo, hi, p = _t_test(eff, se, n - 1, null, level)
    return Estimate(eff, lo, hi, p, float(n - 1), f"paired t ({n} pairs)", n, n)


def one_sample(x, null: float, level: float = LEVEL) -> Estimate:
    """mean(x): the t interval and the two-sided p-value of a mean of ``null``."""
    x = np.asarray(x, float)
    n = len(x)
    m = float(x.mean()) if n else math.nan
    if n < 2:
        return _nan_estimate(m, "-", n, 0)
    se = float(x.std(ddof=1)) / math.sqrt(n)
    if se == 0:
        return Estimate(m, m, m, math.nan, float(n - 1), "t", n, 0)
    lo, hi, p = _t_test(m, se, n - 1, null, level)
    return Estimate(m, lo, hi, p, float(n - 1), "t", n, 0)


def std_ratio(a, b, level: float = LEVEL) -> Estimate:
    """sd(a) / sd(b) with the F interval and the two-sided p-value of a ratio of 1."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    na, nb = len(a), len(b)
    if na < 2 or nb < 2:
        return _nan_estimate(math.nan, "-", na, nb)
    va, vb = a.var(ddof=1), b.var(ddof=1)
    if va == 0 or vb == 0:
        return _nan_estimate(math.sqrt(va / vb) if vb > 0 else math.nan, "F", na, nb)
    f = va / vb
    d1, d2 = na - 1, nb - 1
    lo = f / float(_st.f.ppf(0.5 + level / 2, d1, d2))
    hi = f / float(_st.f.ppf(0.5 - level / 2, d1, d2))
    p = float(min(1.0, 2 * min(_st.f.cdf(f, d1, d2), _st.f.sf(f, d1, d2))))
    return Estimate(math.sqrt(f), math.sqrt(lo), math.sqrt(hi), p, float(d1), "F", na, nb)


def holm(pvalues, family_size: int | None = None) -> list[float]:
    """Holm's step-down adjusted p-values. NaN entries (no test) stay NaN and count in the
    family as a p-value of 1 (the family is what was planned, not what has runs yet);
    ``family_size`` may name a larger planned family."""
    p = [float(x) for x in pvalues]
    m = max(len(p), family_size or 0)
    order = sorted((x, i) for i, x in enumerate(p) if not math.isnan(x))
    out = [math.nan] * len(p)
    running = 0.0
    for rank, (x, i) in enumerate(order):
        running = max(running, min(1.0, (m - rank) * x))
        out[i] = running
    return out
