"""Across-seed statistics of one table cell."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

BOOTSTRAP_SAMPLES = 10_000
BOOTSTRAP_SEED = 0  # fixed: the tables are byte-for-byte reproducible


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
        # population std (ddof=0), numpy's default, as RL papers' "mean +- std over runs" use
        return float(np.std(self.values)) if self.values else math.nan

    def ci95(self) -> tuple[float, float]:
        """Percentile bootstrap 95% interval of the mean over seeds (resampling runs)."""
        if not self.values:
            return math.nan, math.nan
        x = np.asarray(self.values, dtype=float)
        if len(x) == 1:
            return float(x[0]), float(x[0])
        rng = np.random.default_rng(BOOTSTRAP_SEED)
        idx = rng.integers(0, len(x), size=(BOOTSTRAP_SAMPLES, len(x)))
        means = x[idx].mean(axis=1)
        lo, hi = np.percentile(means, [2.5, 97.5])
        return float(lo), float(hi)


def make_cell(values, seeds, partial_flags, paths) -> Cell:
    """A cell from parallel sequences, dropping NaN values (a metric the run never reached)."""
    keep = [(float(v), int(s), bool(p), str(q))
            for v, s, p, q in zip(values, seeds, partial_flags, paths, strict=True)
            if v is not None and not math.isnan(float(v))]
    keep.sort(key=lambda t: (t[1], t[3]))
    return Cell(tuple(k[0] for k in keep), tuple(k[1] for k in keep),
                sum(k[2] for k in keep), tuple(sorted(k[3] for k in keep if k[2])))
