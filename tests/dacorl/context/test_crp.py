import numpy as np
import pytest

from dacorl.context import CRPContextDetector


def test_first_task_founds_context_zero():
    det = CRPContextDetector(alpha=0.7, sigma=0.2)
    assert det.assign(np.array([1.0, 2.0])) == 0
    assert det.num_contexts == 1
    assert np.allclose(det.centroids, [[1.0, 2.0]]) and np.allclose(det.counts, [1])


def test_far_feature_opens_a_new_context_and_near_one_joins():
    det = CRPContextDetector(alpha=0.5, sigma=0.1)
    det.assign(np.zeros(2))
    assert det.assign(np.array([1.0, 0.0])) == 1  # d^2/(2 s^2) = 50: p_new >> p_0
    assert det.num_contexts == 2
    assert np.allclose(det.centroids[1], [1.0, 0.0])
    z = det.assign(np.array([0.02, 0.0]))
    assert z == 0 and det.num_contexts == 2
    assert np.allclose(det.counts, [2, 1])


def test_update_rule_by_hand():
    sigma, alpha = 0.5, 0.3
    det = CRPContextDetector(alpha=alpha, sigma=sigma)
    det.assign(np.array([0.0]))
    x = np.array([0.4])
    # log-weights: log 1 - 0.16 / 0.5 for context 0, log 0.3 for the new one
    w = np.exp([np.log(1.0) - 0.16 / (2 * sigma**2), np.log(alpha)])
    p = w / w.sum()
    assert p[1] < p[0]  # no new context
    z = det.assign(x)
    assert z == 0 and det.num_contexts == 1
    mu = 0.0 + p[0] / (1 + p[0]) * (0.4 - 0.0)
    assert det.centroids[0, 0] == pytest.approx(mu)
    assert np.allclose(det.last_posterior, p)
    assert det.counts[0] == 2


def test_new_context_centroid_stays_at_x_and_old_ones_move_by_their_share():
    sigma, alpha = 0.3, 0.9
    det = CRPContextDetector(alpha=alpha, sigma=sigma)
    det.assign(np.array([0.0]))
    x = np.array([0.6])
    w = np.exp([-0.36 / (2 * sigma**2), np.log(alpha)])
    p = w / w.sum()
    assert p[1] > p[0]
    assert det.assign(x) == 1
    assert det.centroids[0, 0] == pytest.approx(p[0] / (1 + p[0]) * 0.6)
    assert det.centroids[1, 0] == pytest.approx(0.6)  # m = 0: mu moves fully onto x = itself
    assert np.allclose(det.counts, [1, 1])


def test_strict_inequality_for_a_new_context():
    # p_new == p_0 exactly: log 1 - d^2/2s^2 == log alpha  -> no new context
    sigma = 1.0
    alpha = np.exp(-0.5)
    det = CRPContextDetector(alpha=alpha, sigma=sigma)
    det.assign(np.array([0.0]))
    assert det.assign(np.array([1.0])) == 0
    assert det.num_contexts == 1


def test_alpha_zero_never_creates_a_context():
    det = CRPContextDetector(alpha=0.0, sigma=0.01)
    rng = np.random.default_rng(0)
    for _ in range(20):
        assert det.assign(rng.normal(size=3) * 100) == 0
    assert det.num_contexts == 1 and det.counts[0] == 20


def test_no_underflow_with_112_dimensional_features():
    det = CRPContextDetector(alpha=0.5, sigma=0.05)
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=112), rng.normal(size=112) + 3.0
    det.assign(a)
    # plain-space weights would all be exp(-huge) = 0 -> nan; log space picks correctly
    assert det.assign(b) == 1
    assert np.isfinite(det.last_posterior).all()
    assert det.assign(a + 1e-3) == 0
    assert det.assign(b + 1e-3) == 1
    assert det.num_contexts == 2


def test_infer_is_map_without_update_and_ties_go_to_the_lowest_index():
    det = CRPContextDetector(alpha=0.9, sigma=0.05)
    det.assign(np.array([0.0]))
    det.assign(np.array([2.0]))
    state = (det.centroids.copy(), det.counts.copy())
    assert det.infer(np.array([1.9])) == 1
    assert det.infer(np.array([1.0])) == 0  # equidistant
    assert np.array_equal(det.centroids, state[0]) and np.array_equal(det.counts, state[1])


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="context.alpha"):
        CRPContextDetector(alpha=-0.1, sigma=1)
    with pytest.raises(ValueError, match="context.sigma"):
        CRPContextDetector(alpha=0.1, sigma=0)


# ---- what the detector's mutants showed missing (issue 13) -----------------------------------
def test_first_task_posterior_and_infer_before_any_assign():
    det = CRPContextDetector(alpha=0.7, sigma=0.2)
    assert det.num_contexts == 0 and len(det.counts) == 0
    msg = r"^infer\(\) before any assign\(\): no context exists yet$"
    with pytest.raises(RuntimeError, match=msg):
        det.infer(np.zeros(2))
    det.assign(np.array([[1.0, 2.0, 3.0]]))  # any shape: flattened
    assert det.centroids.shape == (1, 3)
    assert np.array_equal(det.last_posterior, [1.0])
    assert det.infer(np.array([[5.0], [5.0], [5.0]])) == 0


def test_log_space_keeps_the_posterior_finite_when_every_weight_underflows():
    # alpha = 0 (log w_new = -inf) and a far feature (log w_0 ~ -1e5): exp underflows to 0
    # for every candidate unless the maximum is subtracted first
    det = CRPContextDetector(alpha=0.0, sigma=0.01)
    det.assign(np.zeros(2))
    p = det.posterior(np.array([3.0, 3.0]))
    assert np.isfinite(p).all() and np.allclose(p, [1.0, 0.0])
    det.assign(np.array([3.0, 3.0]))
    assert np.isfinite(det.centroids).all()
    # and with two contexts the nearer takes (almost) all the mass, the far one none
    det2 = CRPContextDetector(alpha=0.5, sigma=0.01)
    det2.assign(np.zeros(2))
    det2.assign(np.array([10.0, 0.0]))
    p = det2.posterior(np.array([9.0, 0.0]))  # d^2 / 2 s^2 = 5000 to the nearer context
    assert np.isfinite(p).all() and np.allclose(p, [0.0, 0.0, 1.0])


def test_posterior_by_hand_with_two_contexts_and_counts():
    sigma, alpha = 0.8, 0.4
    det = CRPContextDetector(alpha=alpha, sigma=sigma)
    det.assign(np.array([0.0, 0.0]))
    det.assign(np.array([0.1, 0.0]))  # joins context 0: m_0 = 2
    det._mu.append(np.array([2.0, 0.0]))  # a second context set by hand
    det._m.append(1.0)
    x = np.array([1.2, 0.5])
    mu0 = det.centroids[0]
    logw = [
        np.log(2.0) - ((x - mu0) ** 2).sum() / (2 * sigma**2),
        np.log(1.0) - ((x - np.array([2.0, 0.0])) ** 2).sum() / (2 * sigma**2),
        np.log(alpha),
    ]
    w = np.exp(logw)
    assert np.allclose(det.posterior(x), w / w.sum())


def test_every_kept_context_moves_by_its_share_and_only_the_map_one_counts():
    sigma, alpha = 1.0, 0.05
    det = CRPContextDetector(alpha=alpha, sigma=sigma)
    det.assign(np.array([0.0]))
    det._mu.append(np.array([2.0]))
    det._m.append(3.0)
    x = np.array([1.2])
    p = det.posterior(x)
    assert p[2] < max(p[:2])  # no new context
    assert det.assign(x) == 1
    want0 = 0.0 + p[0] / (1 + p[0]) * (1.2 - 0.0)
    want1 = 2.0 + p[1] / (3 + p[1]) * (1.2 - 2.0)
    assert np.allclose(det.centroids[:, 0], [want0, want1])
    assert np.allclose(det.counts, [1.0, 4.0])
    assert np.allclose(det.last_posterior, p) and len(det.last_posterior) == 3


def test_map_uses_the_euclidean_distance_after_the_update():
    det = CRPContextDetector(alpha=0.9, sigma=0.05)
    det.assign(np.array([0.0, 0.0]))
    det.assign(np.array([3.0, 3.0]))
    det.assign(np.array([-3.0, 3.0]))
    assert det.num_contexts == 3
    # signed sums of differences would pick another context for these
    assert det.infer(np.array([-2.0, 2.5])) == 2
    assert det.infer(np.array([2.5, 2.0])) == 1
    assert det.infer(np.array([0.5, -0.5])) == 0


def test_state_dict_holds_the_parameters_and_the_state():
    det = CRPContextDetector(alpha=0.7, sigma=0.2)
    det.assign(np.array([1.0, 2.0]))
    det.assign(np.array([5.0, 5.0]))
    s = det.state_dict()
    assert set(s) == {"alpha", "sigma", "mu", "m"}
    assert s["alpha"] == 0.7 and s["sigma"] == 0.2
    assert np.allclose(s["mu"], det.centroids) and s["m"] == [1.0, 1.0]
    assert isinstance(s["mu"], list)


def test_a_fresh_detector_has_an_empty_posterior():
    assert len(CRPContextDetector(alpha=0.5, sigma=1.0).last_posterior) == 0


def test_alpha_zero_raises_no_warning_on_log_zero():
    import warnings

    det = CRPContextDetector(alpha=0.0, sigma=1.0)
    det.assign(np.zeros(2))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        p = det.posterior(np.ones(2))
    assert p[-1] == 0.0
