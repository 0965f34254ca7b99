"""The blind choice between context.features options (analysis/feature_options.py)."""

import numpy as np

from analysis.detector import detector_assignments
from analysis.feature_options import (
    MARGIN,
    Explored,
    agreement,
    check,
    choose_option,
    detect,
    study_markdown,
)
from analysis.select import choose_sigma_alpha
from dacorl.context.standardize import StandardizedCRPDetector


def synthetic(seed: int, t: int = 30) -> Explored:
    """One task sequence (two contexts in dim 0, constant within a task) explored with the
    noise of learning seed ``seed``: dims 1-2 noise of very unequal std."""
    labels = np.array([0, 1] + list(np.random.default_rng(99).integers(0, 2, t - 2)))
    rng = np.random.default_rng(seed)
    n = rng.integers(200, 400, t).astype(float)
    obs_std = np.array([0.0, 40.0, 0.5])
    mean = np.stack(
        [
            labels + rng.normal(0, 0.02, t),
            rng.normal(0, obs_std[1] / np.sqrt(n)),
            rng.normal(0, obs_std[2] / np.sqrt(n)),
        ],
        axis=1,
    )
    m2 = n[:, None] * obs_std**2 * rng.uniform(0.8, 1.2, (t, 3))
    return Explored(mean.copy(), n, mean, m2, labels)


def test_scales_are_the_detectors_own_step_by_step():
    ex = synthetic(0)
    det = StandardizedCRPDetector(0.01, 0.2)
    sc = ex.scales()
    for t in range(len(ex.n)):
        det.observe_moments(float(ex.n[t]), ex.mean[t], ex.m2[t])
        assert np.array_equal(det.scale, sc[t])


def test_vectorised_detector_with_scales_is_the_standardized_detector():
    ex = synthetic(1)
    alphas = [1e-30, 1e-8, 1e-3, 0.5]
    for sigma in (0.05, 0.2, 1.0):
        z, k = detector_assignments(ex.features, sigma, alphas, scales=ex.scales())
        for j, a in enumerate(alphas):
            zj, kj = detect(ex, "standardized", sigma, a)
            assert np.array_equal(z[j], zj) and k[j] == kj
    # and without scales, the paper's detector
    z, k = detector_assignments(ex.features, 0.2, alphas)
    for j, a in enumerate(alphas):
        zj, kj = detect(ex, "mean", 0.2, a)
        assert np.array_equal(z[j], zj) and k[j] == kj


def test_agreement_reads_partitions_only_and_zeroes_trivial_ones():
    a = np.array([0, 0, 1, 1, 2, 2])
    assert agreement([a, a, (a + 1) % 3]) == 1.0  # the same partition under other names
    ones, singles = np.zeros(6, int), np.arange(6)
    assert agreement([ones, ones]) == 0.0 and agreement([singles, singles]) == 0.0
    assert agreement([a, np.array([0, 1, 0, 1, 0, 1])]) < 0.1


def test_choose_option_prefers_the_paper_within_the_margin():
    def rows(a_mean, a_std):
        return [
            {"option": "mean", "check": {"1": {"agreement": a_mean}}},
            {"option": "standardized", "check": {"1": {"agreement": a_std}}},
        ]

    assert choose_option(rows(0.3, 0.3 + MARGIN), "1") == "mean"
    assert choose_option(rows(0.3, 0.3 + MARGIN + 0.01), "1") == "standardized"
    assert choose_option(rows(0.9, 0.2), "1") == "mean"


def test_the_rule_on_synthetic_data_standardized_finds_the_contexts():
    seqs = [synthetic(s) for s in range(3)]
    sigmas = tuple(10 ** (k / 5) for k in range(-10, 3))
    alphas = tuple(10 ** (k / 2) for k in range(-60, 1))
    out = {}
    for opt in ("mean", "standardized"):
        scales = [ex.scales() for ex in seqs] if opt == "standardized" else None
        ch = choose_sigma_alpha([ex.features for ex in seqs], sigmas, alphas, scales)
        out[opt] = check(seqs, opt, ch.sigma, ch.alpha)
    assert out["standardized"]["ari_mean"] > 0.9 and out["standardized"]["agreement"] > 0.9
    assert out["mean"]["ari_mean"] < 0.5
    rows = [
        {"option": o, "sigma": 0.1, "alpha": 1e-3, "on_edge": [], "check": {"1": c}}
        for o, c in out.items()
    ]
    st = {
        "env": "toy",
        "dim": 3,
        "selection_tasks_seed": 1,
        "seeds": [0, 1, 2],
        "options": rows,
        "choice": choose_option(rows, "1"),
        "seconds": {"explore": 0.0, "rule": 0.0},
    }
    assert st["choice"] == "standardized"
    md = study_markdown([st])
    assert "| toy | 3 | `standardized` |" in md and "**yes**" in md
