"""The blind rule for context.sigma and context.alpha (analysis/select.py,
docs/hyperparameters.md): the detector setting whose partition is most probable under the
detector's own CRP mixture."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

import analysis.select_rule as sel  # the rule lives there: patch its own names
from analysis.select import (
    choose_sigma_alpha,
    crp_log_prior,
    detector_assignments,
    gaussian_log_marginal,
    partition_score,
    profile_log_marginal,
    select_and_check,
)
from dacorl.context import CRPContextDetector
from dacorl.metrics import adjusted_rand_index

S = 0.05  # within-cluster std of the synthetic features
SIGMAS = tuple(float(10 ** (k / 20)) for k in range(-40, -9))  # 0.01 .. 0.28
ALPHAS = tuple(float(10 ** (k / 2)) for k in range(-24, 3))  # 1e-12 .. 10


@dataclass
class Seq:
    features: np.ndarray
    labels: np.ndarray


def clusters(seed: int, dim: int = 4, flat_dims: int = 0, s: float = S) -> Seq:
    """4 well separated clusters (12, 12, 12, 14 tasks) in random order, std ``s`` per
    dimension, plus ``flat_dims`` constant dimensions (as Ant's zero contact forces)."""
    rng = np.random.default_rng([7, seed])
    centres = np.eye(4, dim) * 0.25  # pairwise distance 0.35, 7 s
    labels = rng.permutation(np.repeat(np.arange(4), [12, 12, 12, 14]))
    x = centres[labels] + s * rng.standard_normal((len(labels), dim))
    return Seq(np.hstack([x, np.zeros((len(x), flat_dims))]), labels)


def test_vectorised_detector_gives_the_detectors_assignments():
    x = clusters(0, flat_dims=3).features[:40]
    alphas = (0.0, 1e-9, 1e-4, 0.05, 0.5, 3.0)
    for sigma in (0.03, 0.07, 0.2):
        z, k = detector_assignments(x, sigma, alphas, chunk=4)  # chunks do not matter
        for j, a in enumerate(alphas):
            det = CRPContextDetector(alpha=a, sigma=sigma)
            assert z[j].tolist() == [det.assign(v) for v in x]
            assert k[j] == det.num_contexts


def test_gaussian_marginal_equals_the_multivariate_normal():
    x = np.random.default_rng(0).normal(size=(9, 3)) * [1.0, 0.5, 0.0]
    z = np.array([0, 1, 0, 2, 1, 1, 0, 2, 2])
    for sigma in (0.3, 2.0):  # tau^2 > 0 and tau^2 = 0
        tau2 = max(x.var(axis=0).mean() - sigma**2, 0.0)
        want = 0.0
        for c in range(3):
            n = int((z == c).sum())
            cov = sigma**2 * np.eye(n) + tau2 * np.ones((n, n))
            for j in range(3):
                r = x[z == c, j] - x[:, j].mean()
                want += -0.5 * (
                    n * math.log(2 * math.pi)
                    + np.linalg.slogdet(cov)[1]
                    + r @ np.linalg.solve(cov, r)
                )
        assert gaussian_log_marginal(x, z, sigma) == pytest.approx(want)


def test_crp_prior_is_maximised_over_the_concentration():
    z = np.array([0, 0, 1, 0, 2, 1, 0, 0])
    a = np.exp(np.linspace(-5, 5, 20001))
    # CRP(z | a) = a^K prod (n_k - 1)! / prod_{i<T} (a + i), sizes 5, 2, 1
    exact = 3 * np.log(a) + math.log(24) - np.log(a[:, None] + np.arange(8)).sum(1)
    assert crp_log_prior(z) == pytest.approx(exact.max(), abs=1e-4)
    assert crp_log_prior(np.zeros(8, int)) == pytest.approx(0.0, abs=1e-5)  # a -> 0


def test_one_gaussian_as_singletons_ties_one_context_and_the_prior_decides():
    x = S * np.random.default_rng(2).standard_normal((50, 4))
    one, every = np.zeros(50, int), np.arange(50)
    g1, s1 = profile_log_marginal(x, one)
    gt, _ = profile_log_marginal(x, every)
    assert g1 == pytest.approx(gt, abs=1e-6)  # both are N(m, v I)
    assert s1 == pytest.approx(np.sqrt(x.var(axis=0).mean()))
    assert partition_score(x, one)[0] > partition_score(x, every)[0]


def _recovers(ch, s: float = S) -> bool:
    ks = ch.num_contexts[ch.sigmas.index(ch.sigma), ch.alphas.index(ch.alpha)]
    return 0.7 * s <= ch.sigma <= 1.5 * s and all(k == 4 for k in ks)


def test_the_rule_finds_the_within_cluster_scale_and_the_clusters():
    ch = choose_sigma_alpha([clusters(s).features for s in range(3)], SIGMAS, ALPHAS)
    assert _recovers(ch), (ch.sigma, ch.alpha)
    assert not ch.on_edge
    assert ch.alpha_range[0] <= ch.alpha <= ch.alpha_range[1]
    # features scaled by a grid ratio: sigma scales with them, alpha stays
    c = 10 ** (6 / 20)
    big = choose_sigma_alpha([c * clusters(s).features for s in range(3)], SIGMAS, ALPHAS)
    assert big.sigma == SIGMAS[SIGMAS.index(ch.sigma) + 6] and big.alpha == ch.alpha
    assert big.fitted_sigma == pytest.approx(c * ch.fitted_sigma)


def test_constant_dimensions_do_not_make_every_task_a_context():
    # an isotropic base measure is no sharper than the contexts in flat dimensions
    ch = choose_sigma_alpha([clusters(s, flat_dims=8).features for s in range(3)], SIGMAS, ALPHAS)
    ks = ch.num_contexts[ch.sigmas.index(ch.sigma), ch.alphas.index(ch.alpha)]
    assert all(4 <= k <= 6 for k in ks), ks


def test_one_cluster_gives_one_context():
    rng = np.random.default_rng(3)
    ch = choose_sigma_alpha([S * rng.standard_normal((50, 4)) for _ in range(3)], SIGMAS, ALPHAS)
    ks = ch.num_contexts[ch.sigmas.index(ch.sigma), ch.alphas.index(ch.alpha)]
    assert all(k == 1 for k in ks), ks
    assert 0.7 * S <= ch.sigma <= 1.5 * S


def test_labels_never_move_the_choice():
    seqs = [clusters(s) for s in range(3)]
    rng = np.random.default_rng(1)
    variants = {
        "true": seqs,
        "shuffled": [Seq(q.features, rng.permutation(q.labels)) for q in seqs],
        "nine clusters": [Seq(q.features, np.arange(len(q.labels)) % 9) for q in seqs],
    }
    out = {n: select_and_check(v, {1: v}, SIGMAS, ALPHAS) for n, v in variants.items()}
    for n in ("shuffled", "nine clusters"):
        assert (out[n]["sigma"], out[n]["alpha"], out[n]["score"]) == (
            out["true"]["sigma"],
            out["true"]["alpha"],
            out["true"]["score"],
        )
        assert out[n]["check"]["1"]["K_T"] == out["true"]["check"]["1"]["K_T"]
    # ... while the reported check does read them
    assert out["true"]["check"]["1"]["ari_mean"] == 1.0
    assert out["shuffled"]["check"]["1"]["ari_mean"] < 0.3
    det = CRPContextDetector(out["true"]["alpha"], out["true"]["sigma"])
    assign = [det.assign(x) for x in seqs[0].features]
    assert out["true"]["check"]["1"]["ari"][0] == adjusted_rand_index(seqs[0].labels, assign)


@pytest.mark.parametrize("part", ["gaussian_log_marginal", "crp_log_prior"])
def test_a_flipped_sign_breaks_the_rule(monkeypatch, part):
    real = getattr(sel, part)
    monkeypatch.setattr(sel, part, lambda *a: -real(*a))
    ch = choose_sigma_alpha([clusters(s).features for s in range(3)], SIGMAS, ALPHAS)
    assert not _recovers(ch)
