"""Table VII's alpha ranges and the Table III alphas (analysis/detection.py): the log-alpha grid,
the bisection over it, the alpha chosen per K_T, and their rendering."""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from analysis import detection
from analysis.detection import (
    LINEAR,
    LOG_ALPHA_MAX,
    LOG_ALPHA_MIN,
    PER_DECADE,
    DetectionStudy,
    choose_alpha,
    decades,
    detection_results,
    linear_grid,
    log_grid,
)
from analysis.style import NAVIGATION, TABLE3_EXPERIMENT

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def det(detection_file) -> dict:
    """Defaults and intervals, computed once for the session's workers (a fresh cache; the
    MuJoCo envs have defaults and no intervals)."""
    return json.loads(detection_file.read_text())


# -- the grids ---------------------------------------------------------------------------------
def test_log_grid_is_zero_then_100_points_per_decade_at_config_precision():
    g = log_grid()
    n = (LOG_ALPHA_MAX - LOG_ALPHA_MIN) * PER_DECADE
    assert (LOG_ALPHA_MIN, LOG_ALPHA_MAX, PER_DECADE) == (-120, 1, 100)
    assert len(g) == n + 2 and g[0] == 0.0 and g[1] == 1e-120 and g[-1] == 10.0
    assert np.all(np.diff(g) > 0)
    steps = np.diff(np.log10(g[1:]))  # a factor 10**0.01 between neighbours, to rounding
    assert np.allclose(steps, 1 / PER_DECADE, atol=1e-5)
    # every grid alpha is exactly what a config or an override carries ("{:g}")
    assert all(float(f"{a:g}") == a for a in g)
    assert not g.flags.writeable
    lin = linear_grid()
    assert len(lin) == 1001 and lin[1] == 0.001 and lin[-1] == 1.0


def test_decades():
    assert decades(1e-36, 1e-30) == pytest.approx(6.0)
    assert decades(0.006, 0.222) == pytest.approx(math.log10(37))
    assert decades(0.0, 0.005) == math.inf and decades(2e-5, 2e-5) == 0.0


# -- the bisection -------------------------------------------------------------------------------
class _Steps(DetectionStudy):
    """A study whose K_T(alpha) is a given step function (no features)."""

    def __init__(self, edges: list[float], ks: list[int]):
        # K_T = ks[i] for edges[i-1] <= alpha < edges[i] (edges[-1] = inf), ks[0] below edges[0]
        self.edges, self.ks, self._k, self.calls = edges, ks, {}, 0

    def k_of(self, alpha: float) -> int:
        self.calls += 1
        return self.ks[int(np.searchsorted(self.edges, alpha, side="right"))]

    def k_on_grid(self, grid=None) -> np.ndarray:
        return np.array([self.k_of(a) for a in (log_grid() if grid is None else grid)])


def test_bisection_on_a_known_step_function():
    g = log_grid()
    # K 1 below 1e-80, 2 to 1e-40, 3 to 3e-20 (not a grid point), 5 (4 skipped) on one grid
    # point, 6 to 0.01, then 9 (7, 8 never)
    e5 = g[np.searchsorted(g, 3e-20)]  # the first grid point >= 3e-20
    nxt = g[np.searchsorted(g, 3e-20) + 1]
    st = _Steps([1e-80, 1e-40, 3e-20, nxt, 0.01], [1, 2, 3, 5, 6, 9])
    iv = st.intervals()
    before = lambda a: float(g[np.searchsorted(g, a) - 1])  # noqa: E731
    assert iv == {
        1: [0.0, before(1e-80)],
        2: [1e-80, before(1e-40)],
        3: [1e-40, before(3e-20)],
        5: [float(e5), float(e5)],
        6: [float(nxt), before(0.01)],
    }
    assert st.calls < 300  # bisection, not the 12,102 grid points
    assert st.intervals_full_grid() == iv
    assert st.intervals(k_max=3) == {k: v for k, v in iv.items() if k <= 3}


def test_bisection_equals_every_grid_point_on_a_real_sequence(det):
    # Type II, learning seed 0: K_T 1 to 8 each over a range (three over less than a tenth
    # of a decade: a coarser grid or an off-by-one at a range's end shows here)
    st = DetectionStudy(det["defaults"]["navigation_type2"], 0)
    fast = st.intervals()
    assert sorted(fast) == list(range(1, 9))
    g = log_grid()
    full = st.intervals_full_grid()  # every point, by the other implementation of the detector
    assert fast == full
    some = log_grid()[::97]  # the two detectors agree point by point, not only on the ranges
    assert st.k_on_grid(some).tolist() == [st.detect(a).num_contexts for a in some]
    assert fast == {int(k): v for k, v in det["intervals"]["navigation_type2"]["0"].items()}
    for a, b in itertools.pairwise(sorted(fast)):  # adjacent ranges: neighbouring points
        i, j = np.searchsorted(g, fast[a][1]), np.searchsorted(g, fast[b][0])
        assert j == i + 1
    for k, (lo, hi) in fast.items():  # each end gives K_T, the point beyond it does not
        i, j = np.searchsorted(g, lo), np.searchsorted(g, hi)
        assert st.detect(lo).num_contexts == k == st.detect(hi).num_contexts
        if i > 0:
            assert st.detect(g[i - 1]).num_contexts != k
        assert st.detect(g[j + 1]).num_contexts != k
    # seed 0's alphas of K_T >= 2 are all far below the paper's grid: there only K_T = 1
    assert fast[8][1] < 1e-3
    assert {int(k) for k in det["intervals"][LINEAR]["navigation_type2"]["0"]} == {1}


def test_linear_grid_intervals_are_kept(det):
    st = DetectionStudy(det["defaults"]["navigation_type1"], 1)
    lin = linear_grid(0.1)
    fast = st.intervals(grid=lin)
    assert fast == st.with_sigma(st.sigma).intervals_full_grid(grid=lin)
    assert fast[1] == [0.0, 0.0]  # any alpha >= 0.001 opens more than one context here
    got = {int(k): v for k, v in det["intervals"][LINEAR]["navigation_type1"]["1"].items()}
    assert {k: v for k, v in got.items() if v[1] <= 0.1} == fast


# -- the alpha per K_T (Table III sweeps) -------------------------------------------------------
def test_choose_alpha_takes_the_most_seeds_then_the_log_middle_of_seed_0():
    g = log_grid()
    by_seed = {
        "0": {"1": [0.0, 1e-50], "2": [1.02329e-50, 9.77237e-31], "3": [1e-30, 1e-10]},
        "1": {"1": [0.0, 1e-60], "2": [1.02329e-60, 1e-40], "3": [1.02329e-40, 1e-12]},
        "2": {"1": [0.0, 1e-55], "2": [1.02329e-55, 1e-45]},
    }
    assert choose_alpha(by_seed, 1) == 0.0  # from 0: 0 itself, K_T = 1 everywhere
    # K_T 2 on all three seeds only in [1.02e-50, 1e-45]: its point nearest seed 0's
    # log-middle 1e-40 is its top
    assert choose_alpha(by_seed, 2) == 1e-45
    # K_T 3 on both seeds that reach it in [1e-30, 1e-12]; seed 0's log-middle 1e-20
    a = choose_alpha(by_seed, 3)
    assert a == 1e-20 and a in g
    assert choose_alpha(by_seed, 4) is None
    # seed 0 missing the K_T: the first seed that reaches it
    assert choose_alpha({"1": {"3": [1e-8, 1e-6]}}, 3) == pytest.approx(1e-7, rel=1e-5)
    # the paper's linear grid, when the intervals are on it
    lin = linear_grid()
    assert choose_alpha({"0": {"4": [0.297, 0.632]}}, 4, grid=lin) == pytest.approx(0.433)


def test_table3_alphas_are_the_ones_detection_chooses_and_give_their_k(det):
    from dacorl.config import compose_config

    for env in NAVIGATION:
        exp = TABLE3_EXPERIMENT[env]
        cfg = yaml.safe_load((REPO / "conf/experiment" / f"{exp}.yaml").read_text())
        written = str(cfg["hydra"]["sweeper"]["params"]["context.alpha"]).split(",")
        iv = det["intervals"][env]
        chosen = [choose_alpha(iv, k) for k in range(1, 9)]
        # what `python -m analysis alphas` prints; regenerate after a change of sigma or conf
        assert written == [f"{a:g}" for a in chosen if a is not None], exp
        g = log_grid()
        studies: dict[str, DetectionStudy] = {}
        for k, a in enumerate(chosen, start=1):
            spans = [v[str(k)] for v in iv.values() if str(k) in v]
            if a is None:
                assert not spans
                continue
            # on as many seeds as any alpha of the grid, and truly (the first of them replayed)
            most = max(sum(lo <= x <= hi for lo, hi in spans) for x in g)
            hits = [s for s, v in iv.items() if str(k) in v and v[str(k)][0] <= a <= v[str(k)][1]]
            assert len(hits) == most, (env, k)
            s = min(hits, key=int)
            if s not in studies:
                studies[s] = DetectionStudy(det["defaults"][env], int(s))
            assert studies[s].detect(float(f"{a:g}")).num_contexts == k, (env, k, a, s)
        # Hydra reads each as the float it is (3.16228e-33, 1e-05, 0 ...)
        for v in written:
            c = compose_config([f"+experiment={exp}", f"context.alpha={v}"])
            assert isinstance(c.context.alpha, float) and c.context.alpha == float(v)


# -- the cache ----------------------------------------------------------------------------------
def test_a_stale_detection_cache_is_not_used(det, tmp_path, monkeypatch):
    f = tmp_path / f"detection-v{detection.CACHE_VERSION}.json"
    real = json.loads(json.dumps(det))
    stale = dict(real, key="an-older-key", intervals={"navigation_type1": {"0": {"1": [0, 1]}}})
    f.write_text(json.dumps(stale))
    monkeypatch.setattr(detection, "compose_env_defaults", lambda envs: real["defaults"])
    got = detection_results(list(NAVIGATION), tmp_path, seeds=(0,))
    assert got["intervals"] == {
        **{e: {"0": real["intervals"][e]["0"]} for e in NAVIGATION},
        LINEAR: {e: {"0": real["intervals"][LINEAR][e]["0"]} for e in NAVIGATION},
    }
    assert json.loads(f.read_text())["key"] == got["key"] != "an-older-key"
    assert detection.CACHE_VERSION >= 2 and detection.grid_key() in real["key"]
    # the key follows the grid: another resolution, another key
    monkeypatch.setattr(detection, "PER_DECADE", 10)
    assert detection.grid_key() not in real["key"]


# -- Table VII ----------------------------------------------------------------------------------
def _ctx(det):
    import pandas as pd

    from analysis.select import Context

    return Context(runs=pd.DataFrame(), defaults=det["defaults"], intervals=det["intervals"])


def test_alpha_text_is_readable_at_any_scale():
    from analysis.tables import NA, _alpha, _decades, _range

    assert [_alpha(x) for x in (0.0, 0.00178, 0.31, 3.16228e-36, 1e-5, 1.0)] == [
        "0",
        "0.0018",
        "0.31",
        "3.2e-36",
        "1.0e-5",
        "1",
    ]
    assert _alpha(3.16228e-36, tex=True) == "3.2{\\times}10^{-36}"
    assert _range([3.16228e-36, 1.12202e-30]) == "3.2e-36 – 1.1e-30"
    assert _range([2e-5, 2e-5]) == "2.0e-5" and _range(NA) == "-"
    assert _decades([3.16228e-36, 1.12202e-30]) == "5.55" and _decades([0.0, 1e-9]) == "∞"
    assert _decades(NA) == ""


def test_table7_shows_ours_beside_the_papers_with_widths_in_decades(det):
    from analysis.tables import _range, load_paper_values, table7, to_csv, to_latex, to_markdown

    ctx = _ctx(det)
    t = table7(ctx, load_paper_values())
    md = to_markdown(t, ctx)
    seed0 = det["intervals"]["navigation_type3"]["0"]
    lo, hi = seed0["4"]
    assert f" {_range([lo, hi])} | {decades(lo, hi):.2f} |" in md
    assert "decades" in md and "∞" in md and "paper's grid" in md and "not the paper's" in md
    assert "[0.188, 0.818]" in md  # the paper's Type III K_T = 4, as it prints it
    tex = to_latex(t, ctx)
    assert "\\times}10^{" in tex and "$\\infty$" in tex and "\\toprule" in tex
    rows = list(csv.DictReader(io.StringIO(to_csv(t, ctx))))
    assert {r["seed"] for r in rows} == {"0", "1", "2", "3", "4"}
    r = next(
        r for r in rows if (r["row"], r["column"], r["seed"]) == ("4", "navigation_type3", "0")
    )
    # machine-readable: the very grid values, and the width in decades
    assert [float(r["alpha_low"]), float(r["alpha_high"])] == [lo, hi]
    assert float(r["width_decades"]) == pytest.approx(decades(lo, hi), abs=1e-5)
    assert float(r["paper_width_decades"]) == pytest.approx(math.log10(0.818 / 0.188), abs=1e-5)
    assert r["linear_low"] == r["linear_high"] == ""  # no alpha >= 0.001 gives K_T 4 there
    one = next(
        r for r in rows if (r["row"], r["column"], r["seed"]) == ("1", "navigation_type1", "0")
    )
    assert one["alpha_low"] == "0" and one["width_decades"] == "inf"
