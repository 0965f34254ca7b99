"""``context.features``: the default is the paper's detector bit for bit; ``standardized``
divides each dimension by the std of the exploration observations seen so far, and only
those."""

import numpy as np
import pytest

from dacorl.config import CONTEXT_FEATURES, ConfigError, compose_config, validate
from dacorl.context import CRPContextDetector
from dacorl.context.features import Exploration
from dacorl.context.standardize import (
    FEATURE_OPTIONS,
    StandardizedCRPDetector,
    make_detector,
    task_moments,
)
from dacorl.methods.contexts import FeatureContexts
from dacorl.metrics import adjusted_rand_index
from dacorl.rollout import Rollout
from dacorl.state import load_vars, plain_vars


def exploration(obs: np.ndarray, steps: np.ndarray) -> Exploration:
    """One task's Exploration: obs (H + 1, B, d), episode b stepped steps[b] times (its
    observations obs[:steps[b]] and the last one obs[steps[b]])."""
    h = obs.shape[0] - 1
    mask = np.arange(h)[:, None] < steps[None, :]
    last = obs[steps, np.arange(obs.shape[1])]
    ro = Rollout(obs[:h], np.zeros((h, obs.shape[1], 1)), np.zeros((h, obs.shape[1])), mask, last)
    feat = ((obs[:h] * mask[..., None]).sum(axis=(0, 1)) + last.sum(axis=0)) / (
        mask.sum() + len(last)
    )
    return Exploration(feat[None], ro, obs.shape[1])


def synthetic_task(
    rng, value: float, noise_std: float, n_steps: int = 30, episodes: int = 4
) -> Exploration:
    """dim 0: the task (constant within it); dim 1: observation noise of std noise_std."""
    obs = np.stack(
        [
            np.full((n_steps + 1, episodes), value),
            rng.normal(0, noise_std, (n_steps + 1, episodes)),
        ],
        axis=-1,
    )
    return exploration(obs, rng.integers(n_steps // 2, n_steps + 1, episodes))


def run(det, tasks) -> list[int]:
    ctx = FeatureContexts(det)
    return [ctx.assign(e, -1) for e in tasks]


def test_task_moments_are_the_pooled_observations_of_the_feature():
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(11, 3, 2))
    steps = np.array([10, 4, 7])
    e = exploration(obs, steps)
    pooled = np.concatenate(
        [obs[:s, b] for b, s in enumerate(steps)] + [obs[s, b][None] for b, s in enumerate(steps)]
    )
    n, mean, m2 = task_moments(e, 0)
    assert n == len(pooled) == steps.sum() + 3
    assert np.allclose(mean, pooled.mean(axis=0)) and np.allclose(mean, e.features[0])
    assert np.allclose(m2 / n, pooled.var(axis=0))


def test_a_dimension_with_huge_noise_no_longer_dominates():
    rng = np.random.default_rng(1)
    values = [0.0, 1.0] * 10  # two contexts in dim 0; dim 1 noise of std 300
    tasks = [synthetic_task(rng, v, 300.0) for v in values]
    labels = [int(v) for v in values]
    z_std = run(StandardizedCRPDetector(alpha=1e-3, sigma=0.2), tasks)
    z_raw = run(CRPContextDetector(alpha=1e-3, sigma=0.2), tasks)
    assert adjusted_rand_index(labels, z_std) == 1.0 and max(z_std) == 1
    assert max(z_raw) > 5 and adjusted_rand_index(labels, z_raw) < 0.3  # the noise splits


def test_the_scale_uses_only_the_tasks_seen_so_far():
    rng = np.random.default_rng(2)
    first = [synthetic_task(rng, v, 1.0) for v in (0.0, 1.0, 0.1, 0.9, 0.05)]
    later_a = [synthetic_task(rng, v, 1.0) for v in (0.5, 0.0, 1.0)]
    later_b = [synthetic_task(rng, v, 50.0) for v in (3.0, -2.0, 0.4, 7.0)]  # other data
    det_a, det_b = StandardizedCRPDetector(0.01, 0.3), StandardizedCRPDetector(0.01, 0.3)
    za = run(det_a, first + later_a)
    zb = run(det_b, first + later_b[::-1])
    assert za[: len(first)] == zb[: len(first)]
    # the scale after the first tasks is their pooled observations' std, nothing more
    det = StandardizedCRPDetector(0.01, 0.3)
    run(det, first)
    pooled = np.concatenate(
        [np.concatenate([e.rollout.obs[e.rollout.mask], e.rollout.last_obs]) for e in first]
    )
    assert np.allclose(det.scale, pooled.std(axis=0), rtol=1e-12)
    assert not np.allclose(det_b.scale, det.scale)


def test_a_constant_dimension_keeps_scale_one():
    rng = np.random.default_rng(3)
    det = StandardizedCRPDetector(0.01, 0.3)
    e = synthetic_task(rng, 0.7, 1.0)
    det.observe(e)
    assert det.scale[0] == 1.0 and det.scale[1] == pytest.approx(1.0, rel=0.3)
    with pytest.raises(RuntimeError, match="observe"):
        StandardizedCRPDetector(0.01, 0.3).assign(np.zeros(2))


def _old_assign(state, x, alpha, sigma):
    """SPEC 2.2 as crp.py computed it before context.features existed (a reference)."""
    mu, m = state
    if not mu:
        mu.append(x.copy())
        m.append(1.0)
        return 0, np.ones(1)
    sq = ((x - np.array(mu)) ** 2).sum(axis=1)
    log_w = np.append(np.log(np.array(m)) - sq / (2 * sigma**2), np.log(alpha))
    log_w -= log_w.max()
    p = np.exp(log_w) / np.exp(log_w).sum()
    keep = p if p[-1] > p[:-1].max() else p[:-1]
    if p[-1] > p[:-1].max():
        mu.append(x.copy())
        m.append(0.0)
    for k, pk in enumerate(keep):
        if m[k] + pk > 0:
            mu[k] = mu[k] + (pk / (m[k] + pk)) * (x - mu[k])
    z = int(np.argmin(((np.array(mu) - x) ** 2).sum(axis=1)))
    m[z] += 1.0
    return z, p


def test_the_default_is_the_paper_detector_bit_for_bit():
    rng = np.random.default_rng(4)
    det = make_detector("mean", 0.05, 0.4)
    assert type(det) is CRPContextDetector
    state = ([], [])
    for x in rng.normal(size=(60, 7)) + rng.integers(0, 3, (60, 1)):
        z_old, p_old = _old_assign(state, x, 0.05, 0.4)
        assert det.assign(x) == z_old
        assert np.array_equal(det.last_posterior, p_old)  # bitwise
    assert np.array_equal(det.centroids, np.array(state[0]))
    assert not hasattr(det, "observe")  # FeatureContexts feeds it as before


def test_state_round_trips_through_a_checkpoint():
    rng = np.random.default_rng(5)
    tasks = [synthetic_task(rng, v, 2.0) for v in (0.0, 1.0, 0.2, 0.8, 0.1, 0.9, 0.5)]
    a = StandardizedCRPDetector(0.01, 0.3)
    run(a, tasks[:4])
    b = StandardizedCRPDetector(0.01, 0.3)
    load_vars(b, plain_vars(a))
    assert run(a, tasks[4:]) == run(b, tasks[4:])
    assert np.array_equal(a.scale, b.scale)


def test_options_and_bad_values():
    assert FEATURE_OPTIONS == CONTEXT_FEATURES and FEATURE_OPTIONS[0] == "mean"
    with pytest.raises(ValueError, match="context.features must be one of mean, standardized"):
        make_detector("zscore", 0.1, 0.1)
    assert compose_config([]).context.features == "mean"
    ok = compose_config(["env=hopper", "context.features=standardized"])
    bad = compose_config(["context.features=zscore"])
    validate(ok)
    with pytest.raises(
        ConfigError,
        match=r"^context.features must be one of mean, "
        r"standardized \(got 'zscore'\)$",
    ):
        validate(bad)
