import numpy as np
import pytest
import torch

from dacorl.algos import make_algo
from dacorl.algos.ppo import (
    PPO,
    LinearFeatureBaseline,
    baseline_features,
    clipped_surrogate,
    gae,
)
from dacorl.config import PPOConfig
from dacorl.policy import MultiHeadPolicy
from dacorl.rollout import Rollout

torch.set_num_threads(1)  # as the runner: several times faster for these small networks


def make_rollout(h=12, b=4, d=3, act_dim=2, seed=0, ends=(12, 5, 9, 1)) -> Rollout:
    """A rollout whose episode j lasts ends[j] steps (zeros after, as collect leaves them)."""
    rng = np.random.default_rng(seed)
    mask = np.arange(h)[:, None] < np.asarray(ends)[None, :]
    obs = rng.normal(size=(h, b, d)) * mask[..., None]
    actions = rng.normal(size=(h, b, act_dim)) * mask[..., None]
    rewards = rng.normal(size=(h, b)) * mask
    return Rollout(obs, actions, rewards, mask, rng.normal(size=(b, d)))


def test_baseline_features_layout():
    obs = np.arange(6, dtype=float).reshape(3, 1, 2)  # H=3, B=1, d=2
    f = baseline_features(obs)
    assert f.shape == (3, 1, 8)
    t = 2 / 100
    assert np.allclose(f[2, 0], [4, 5, 16, 25, t, t**2, t**3, 1])


def test_baseline_fit_is_ridge_least_squares_over_valid_steps():
    ro = make_rollout()
    returns = ro.discounted_returns(0.95)
    # by hand: one row per valid step, features [s, s^2, t/100, (t/100)^2, (t/100)^3, 1]
    rows, ys = [], []
    for t in range(ro.mask.shape[0]):
        for b in range(ro.mask.shape[1]):
            if ro.mask[t, b]:
                s, u = ro.obs[t, b], t / 100
                rows.append(np.concatenate([s, s**2, [u, u**2, u**3, 1.0]]))
                ys.append(returns[t, b])
    x, y = np.array(rows), np.array(ys)
    want = np.linalg.solve(x.T @ x + 1e-5 * np.eye(x.shape[1]), x.T @ y)
    base = LinearFeatureBaseline(1e-5)
    w = base.fit(ro.obs, returns, ro.mask)
    assert np.allclose(w, want, rtol=1e-8, atol=1e-10)
    pred = base.predict(ro.obs)
    assert np.allclose(pred[ro.mask], x @ want)
    # the ridge term matters: an unregularised fit of the same data differs
    plain = np.linalg.lstsq(x, y, rcond=None)[0]
    assert not np.allclose(w, plain, atol=1e-9)


def test_baseline_fits_returns_that_are_linear_in_the_features_exactly():
    ro = make_rollout(h=40, b=8, ends=(40, 30, 35, 40, 12, 40, 25, 40))
    true_w = np.random.default_rng(1).normal(size=2 * 3 + 4)
    target = baseline_features(ro.obs) @ true_w * ro.mask
    base = LinearFeatureBaseline(1e-5)
    base.fit(ro.obs, target, ro.mask)
    assert np.allclose(base.predict(ro.obs)[ro.mask], target[ro.mask], atol=1e-4)


def test_gae_with_lambda_one_is_discounted_return_minus_baseline():
    ro = make_rollout()
    values = np.random.default_rng(2).normal(size=ro.rewards.shape)
    adv = gae(ro.rewards, values, ro.mask, 0.95, 1.0)
    want = (ro.discounted_returns(0.95) - values) * ro.mask
    assert np.allclose(adv, want)


def test_gae_with_lambda_zero_is_the_td_error():
    ro = make_rollout()
    values = np.random.default_rng(3).normal(size=ro.rewards.shape) * ro.mask
    adv = gae(ro.rewards, values, ro.mask, 0.9, 0.0)
    nxt = np.vstack([values[1:], np.zeros((1, values.shape[1]))])
    assert np.allclose(adv, (ro.rewards + 0.9 * nxt - values) * ro.mask)
    # the value after an episode's last step counts as zero
    b = 1  # ends after 5 steps
    assert adv[4, b] == pytest.approx(ro.rewards[4, b] - values[4, b])


def test_clipped_surrogate_hand_case():
    ratios = torch.tensor([1.5, 0.5, 1.1, 0.7])
    adv = torch.tensor([1.0, 1.0, -1.0, -1.0])
    old = torch.zeros(4)
    new = torch.log(ratios).requires_grad_(True)
    loss, log_ratio = clipped_surrogate(new, old, adv, 0.2)
    # min(r A, clip(r) A): 1.2 (clipped), 0.5, -1.1, -0.8 (clipped); loss = -mean
    assert loss.item() == pytest.approx(-(1.2 + 0.5 - 1.1 - 0.8) / 4)
    assert torch.allclose(log_ratio, new)
    loss.backward()
    # clipped terms carry no gradient; the others d(-r A / 4)/d log r = -r A / 4
    assert torch.allclose(new.grad, torch.tensor([0.0, -0.5 / 4, 1.1 / 4, 0.0]))


def synthetic_task(policy, rng, h=30, b=16):
    """A rollout from ``policy`` where reward favours actions near +0.5 in every dimension."""
    obs = rng.normal(size=(h, b, policy.obs_dim))
    actions = np.stack([policy.act_numpy(obs[t], 0, rng) for t in range(h)])
    rewards = -np.abs(actions - 0.5).sum(axis=2)
    mask = np.ones((h, b), dtype=bool)
    return Rollout(obs, actions, rewards, mask, obs[-1])


def surrogate(policy, ro, adv, old_log_prob, clip=0.2):
    obs = torch.from_numpy(ro.obs[ro.mask].astype(np.float32))
    act = torch.from_numpy(ro.actions[ro.mask].astype(np.float32))
    with torch.no_grad():
        loss, _ = clipped_surrogate(policy.log_prob(obs, act, 0), old_log_prob,
                                    torch.from_numpy(adv.astype(np.float32)), clip)
    return -loss.item()


def test_update_improves_the_surrogate_and_runs_the_extra_loss_every_epoch():
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    policy = MultiHeadPolicy(4, 2, hidden=32)
    cfg = PPOConfig(name="ppo")
    algo = make_algo(cfg, policy)
    assert isinstance(algo, PPO)
    ro = synthetic_task(policy, rng)

    # the advantages the update uses, reproduced with the module's own pieces
    returns = ro.discounted_returns(cfg.gamma)
    base = LinearFeatureBaseline(cfg.baseline_ridge)
    base.fit(ro.obs, returns, ro.mask)
    adv = gae(ro.rewards, base.predict(ro.obs), ro.mask, cfg.gamma, 1.0)[ro.mask]
    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    obs = torch.from_numpy(ro.obs[ro.mask].astype(np.float32))
    act = torch.from_numpy(ro.actions[ro.mask].astype(np.float32))
    with torch.no_grad():
        old = policy.log_prob(obs, act, 0)
    before = surrogate(policy, ro, adv, old)
    assert before == pytest.approx(0.0, abs=1e-5)  # ratio 1, normalised advantages

    calls = []

    def extra(o):
        calls.append(o.shape)
        return 0.0 * policy.features(o).sum(), {"loss_extra": 0.0}

    logs = algo.update(ro, 0, extra)
    after = surrogate(policy, ro, adv, old)
    assert after > before + 0.01
    assert len(calls) == cfg.epochs and calls[0] == (ro.num_steps, 4)
    assert set(logs) >= {"loss_rl", "loss_total", "approx_kl", "clip_fraction", "entropy",
                         "grad_norm", "baseline_explained_variance", "loss_extra"}
    assert all(isinstance(v, float) and np.isfinite(v) for v in logs.values())
    assert logs["approx_kl"] > 0
    # 5 steps of Adam at lr 1e-3 stay near the old policy: the clip keeps rho within reach
    assert 0 <= logs["clip_fraction"] < 0.5


def test_mean_return_improves_over_iterations():
    torch.manual_seed(1)
    rng = np.random.default_rng(1)
    policy = MultiHeadPolicy(4, 2, hidden=32)
    algo = PPO(PPOConfig(name="ppo"), policy)
    first = None
    for _ in range(30):
        ro = synthetic_task(policy, rng)
        if first is None:
            first = ro.episode_returns.mean()
        algo.update(ro, 0)
    assert synthetic_task(policy, rng).episode_returns.mean() > first + 5


def test_extra_loss_enters_the_gradient():
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    policy = MultiHeadPolicy(4, 2, hidden=16)
    ro = synthetic_task(policy, rng, h=5, b=4)
    algo = PPO(PPOConfig(name="ppo"), policy)
    log_std0 = policy.heads[0].log_std.detach().clone()

    def pull_log_std_up(o):
        return -1e3 * policy.heads[0].log_std.sum(), {}

    logs = algo.update(ro, 0, pull_log_std_up)
    assert (policy.heads[0].log_std.detach() > log_std0 + 4e-3).all()  # 5 Adam steps upward
    assert logs["loss_total"] < logs["loss_rl"]


def test_new_head_params_are_trained_after_add_params():
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    policy = MultiHeadPolicy(4, 2, hidden=16)
    algo = PPO(PPOConfig(name="ppo"), policy)
    k = policy.add_head(copy_from=0)
    algo.add_params(policy.heads[k].parameters())
    w0 = policy.heads[k].out.weight.detach().clone()
    ro = synthetic_task(policy, rng, h=8, b=4)
    algo.update(ro, k)
    assert not torch.equal(policy.heads[k].out.weight, w0)
