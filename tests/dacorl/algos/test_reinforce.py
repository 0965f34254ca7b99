"""REINFORCE (SPEC 3): the update against an independent reference, and a learning check.

Each test names the mutation it exists to catch (the review of issue 13 found the REINFORCE
update had no test at all: a flipped loss sign left the suite green).
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from dacorl.algos import PPO, Reinforce, make_algo
from dacorl.algos.reinforce import flat_steps, make_optimizer
from dacorl.config import AlgoConfig
from dacorl.envs.base import AugmentedBatch
from dacorl.envs.navigation import NavigationFamily
from dacorl.policy import MultiHeadPolicy
from dacorl.rollout import Rollout, collect

torch.set_num_threads(1)


def cfg(**kw) -> AlgoConfig:
    return AlgoConfig(name="reinforce", **kw)


def make_rollout(h=7, d=3, act_dim=2, ends=(7, 3, 5, 1), seed=0) -> Rollout:
    """Episodes of the given lengths; zeros past each end, as ``collect`` leaves them."""
    rng = np.random.default_rng(seed)
    b = len(ends)
    mask = np.arange(h)[:, None] < np.asarray(ends)[None, :]
    obs = rng.normal(size=(h, b, d)) * mask[..., None]
    act = rng.normal(size=(h, b, act_dim)) * mask[..., None]
    rew = rng.normal(size=(h, b)) * mask
    return Rollout(obs, act, rew, mask, rng.normal(size=(b, d)))


def returns_to_go(rewards, mask, gamma):
    """G_t = sum_{u >= t} gamma^(u - t) r_u within each episode, by explicit sums."""
    h, b = rewards.shape
    g = np.zeros((h, b))
    for j in range(b):
        n = int(mask[:, j].sum())
        for t in range(n):
            g[t, j] = sum(gamma ** (u - t) * rewards[u, j] for u in range(t, n))
    return g


def normal_log_prob(policy, obs, act, head):
    """log pi(a|s) through torch.distributions (independent of gaussian_log_prob)."""
    h = torch.relu(obs @ policy.trunk.weight.T + policy.trunk.bias)
    hd = policy.heads[head]
    mean = torch.relu(h @ hd.fc.weight.T + hd.fc.bias) @ hd.out.weight.T + hd.out.bias
    return torch.distributions.Normal(mean, hd.log_std.exp()).log_prob(act).sum(-1)


def reference_step(policy, ro, head, gamma, lr, max_norm, extra=None):
    """What one REINFORCE iteration must do, written out: -mean(log pi * G), SGD, clip."""
    ref = copy.deepcopy(policy)
    m = ro.mask
    obs = torch.tensor(ro.obs[m], dtype=torch.float32)
    act = torch.tensor(ro.actions[m], dtype=torch.float32)
    g = torch.tensor(returns_to_go(ro.rewards, m, gamma)[m], dtype=torch.float32)
    loss_rl = -(normal_log_prob(ref, obs, act, head) * g).sum() / len(g)
    loss = loss_rl + (extra(ref, obs) if extra else 0.0)
    params = list(ref.parameters())
    grads = torch.autograd.grad(loss, params, allow_unused=True)
    grads = [torch.zeros_like(p) if gr is None else gr for p, gr in zip(params, grads, strict=True)]
    norm = torch.sqrt(sum((gr**2).sum() for gr in grads))
    coef = min(1.0, max_norm / (float(norm) + 1e-6))
    with torch.no_grad():
        for p, gr in zip(params, grads, strict=True):
            p -= lr * coef * gr
    return ref, loss_rl.item(), loss.item(), norm.item()


def assert_same_params(a, b, atol=1e-6):
    for (name, x), y in zip(a.named_parameters(), b.parameters(), strict=True):
        assert torch.allclose(x, y, atol=atol, rtol=1e-5), name


# ---- returns-to-go ---------------------------------------------------------------------------
def test_discounted_returns_by_hand():
    # kills: forward instead of backward accumulation, gamma dropped or squared, the mask lost
    rewards = np.array([[1.0, 2.0], [10.0, 0.0], [100.0, 0.0]])
    mask = np.array([[True, True], [True, False], [True, False]])
    ro = Rollout(np.zeros((3, 2, 1)), np.zeros((3, 2, 1)), rewards, mask, np.zeros((2, 1)))
    g = ro.discounted_returns(0.5)
    assert np.allclose(g[:, 0], [1 + 5 + 25, 10 + 50, 100])
    assert np.allclose(g[:, 1], [2, 0, 0])
    assert np.allclose(g, returns_to_go(rewards, mask, 0.5))


def test_flat_steps_keep_exactly_the_valid_steps_in_order():
    ro = make_rollout()
    obs, act, m = flat_steps(ro)
    assert obs.dtype == torch.float32 and act.dtype == torch.float32
    assert obs.shape == (ro.num_steps, 3) and act.shape == (ro.num_steps, 2)
    assert np.array_equal(m, ro.mask)
    assert np.allclose(obs.numpy(), ro.obs[ro.mask]) and np.allclose(
        act.numpy(), ro.actions[ro.mask]
    )


# ---- the update ------------------------------------------------------------------------------
@pytest.mark.parametrize("gamma,lr", [(0.95, 0.02), (0.5, 0.037)])
def test_update_is_one_sgd_step_on_minus_mean_log_prob_times_return(gamma, lr):
    # kills: the loss sign, sum instead of mean, returns undiscounted / reversed / not used,
    # lr or gamma ignored, a second step, grad taken on another head
    torch.manual_seed(0)
    policy = MultiHeadPolicy(3, 2, hidden=16, num_heads=2)
    ro = make_rollout(seed=1)
    algo = Reinforce(cfg(gamma=gamma, lr=lr, max_grad_norm=1e9), policy)
    ref, loss_rl, loss, norm = reference_step(policy, ro, 1, gamma, lr, 1e9)
    logs = algo.update(ro, 1)
    assert_same_params(policy, ref)
    assert logs["loss_rl"] == pytest.approx(loss_rl, rel=1e-5)
    assert logs["loss_total"] == pytest.approx(loss, rel=1e-5)
    assert logs["grad_norm"] == pytest.approx(norm, rel=1e-4)
    assert set(logs) == {"loss_rl", "loss_total", "grad_norm"}
    # head 0 is not trained: no gradient reached it
    assert torch.equal(policy.heads[0].fc.weight, ref.heads[0].fc.weight)


def test_update_raises_the_log_prob_of_a_positive_return_action():
    # kills the loss sign with no reference at all: one step, one action, return +1
    torch.manual_seed(0)
    policy = MultiHeadPolicy(2, 1, hidden=8)
    obs = np.array([[[0.5, -0.5]]])
    act = np.array([[[1.5]]])
    ro = Rollout(obs, act, np.ones((1, 1)), np.ones((1, 1), dtype=bool), obs[0])
    o, a = torch.tensor(obs[0], dtype=torch.float32), torch.tensor(act[0], dtype=torch.float32)
    before = policy.log_prob(o, a, 0).item()
    Reinforce(cfg(), policy).update(ro, 0)
    assert policy.log_prob(o, a, 0).item() > before + 1e-3
    ro.rewards[:] = -1.0  # and lowers it when the return is negative
    before = policy.log_prob(o, a, 0).item()
    Reinforce(cfg(), policy).update(ro, 0)
    assert policy.log_prob(o, a, 0).item() < before - 1e-3


def test_gradient_is_clipped_to_max_grad_norm():
    # kills: no clipping, clipping to another norm, the logged norm taken after clipping
    torch.manual_seed(0)
    policy = MultiHeadPolicy(3, 2, hidden=16)
    ro = make_rollout(seed=2)
    ro.rewards *= 50  # a large gradient
    lr, max_norm = 0.1, 0.05
    before = [p.detach().clone() for p in policy.parameters()]
    ref, _, _, norm = reference_step(policy, ro, 0, 0.95, lr, max_norm)
    logs = Reinforce(cfg(lr=lr, max_grad_norm=max_norm), policy).update(ro, 0)
    assert norm > 10 * max_norm
    assert logs["grad_norm"] == pytest.approx(norm, rel=1e-4)  # before clipping
    step = torch.sqrt(
        sum(((p.detach() - b) ** 2).sum() for p, b in zip(policy.parameters(), before, strict=True))
    )
    assert step.item() == pytest.approx(lr * max_norm, rel=1e-3)
    assert_same_params(policy, ref)


def test_default_config_clips_at_one_with_sgd_002():
    c = cfg()
    assert (c.lr, c.gamma, c.optimizer, c.max_grad_norm) == (0.02, 0.95, "sgd", 1.0)
    torch.manual_seed(0)
    policy = MultiHeadPolicy(3, 2, hidden=16)
    ro = make_rollout(seed=3)
    ro.rewards *= 100
    ref, _, _, norm = reference_step(policy, ro, 0, 0.95, 0.02, 1.0)
    assert norm > 5
    Reinforce(c, policy).update(ro, 0)
    assert_same_params(policy, ref)


def test_small_gradients_are_not_scaled():
    torch.manual_seed(0)
    policy = MultiHeadPolicy(3, 2, hidden=16)
    ro = make_rollout(seed=4)
    ro.rewards *= 1e-3
    ref, _, _, norm = reference_step(policy, ro, 0, 0.95, 0.02, 1.0)
    assert norm < 0.5
    Reinforce(cfg(), policy).update(ro, 0)
    assert_same_params(policy, ref, atol=1e-8)


def test_extra_loss_is_added_to_the_gradient_and_logged():
    # kills: the extra term dropped from the loss or the logs, obs other than the valid steps
    torch.manual_seed(0)
    policy = MultiHeadPolicy(3, 2, hidden=16)
    ro = make_rollout(seed=5)
    seen = []

    def extra(o):
        seen.append(o.clone())
        return 0.3 * policy.heads[0].out.bias.pow(2).sum() + 0.7, {"loss_distill": 1.25}

    ref, loss_rl, loss, _ = reference_step(
        policy,
        ro,
        0,
        0.95,
        0.02,
        1e9,
        extra=lambda p, o: 0.3 * p.heads[0].out.bias.pow(2).sum() + 0.7,
    )
    logs = Reinforce(cfg(max_grad_norm=1e9), policy).update(ro, 0, extra)
    assert_same_params(policy, ref)
    assert logs["loss_distill"] == 1.25
    assert logs["loss_total"] == pytest.approx(loss, rel=1e-5)
    assert logs["loss_rl"] == pytest.approx(loss_rl, rel=1e-5)
    assert len(seen) == 1 and torch.allclose(
        seen[0], torch.tensor(ro.obs[ro.mask], dtype=torch.float32)
    )


def test_new_head_is_trained_after_add_params():
    torch.manual_seed(0)
    policy = MultiHeadPolicy(3, 2, hidden=16)
    algo = Reinforce(cfg(), policy)
    k = policy.add_head(copy_from=0)
    algo.add_params(policy.heads[k].parameters())
    w = policy.heads[k].out.weight.detach().clone()
    algo.update(make_rollout(seed=6), k)
    assert not torch.equal(policy.heads[k].out.weight, w)


def test_make_optimizer_and_make_algo():
    p = [torch.nn.Parameter(torch.zeros(2))]
    sgd = make_optimizer("sgd", p, 0.3)
    adam = make_optimizer("adam", p, 0.004)
    assert type(sgd) is torch.optim.SGD and sgd.param_groups[0]["lr"] == 0.3
    assert type(adam) is torch.optim.Adam and adam.param_groups[0]["lr"] == 0.004
    with pytest.raises(ValueError, match="algo.optimizer must be one of: sgd, adam"):
        make_optimizer("rmsprop", p, 0.1)
    policy = MultiHeadPolicy(3, 2, hidden=8)
    assert type(make_algo(cfg(), policy)) is Reinforce
    from dacorl.config import PPOConfig

    assert type(make_algo(PPOConfig(name="ppo"), policy)) is PPO
    with pytest.raises(ValueError, match="algo must be one of: reinforce, ppo"):
        make_algo(AlgoConfig(name="a2c"), policy)


def test_reinforce_optimizer_uses_the_configured_lr():
    policy = MultiHeadPolicy(3, 2, hidden=8)
    algo = Reinforce(cfg(lr=0.123), policy)
    assert type(algo.opt) is torch.optim.SGD and algo.opt.param_groups[0]["lr"] == 0.123
    assert sum(len(g["params"]) for g in algo.opt.param_groups) == len(list(policy.parameters()))


# ---- learning --------------------------------------------------------------------------------
def test_reinforce_learns_one_navigation_task():
    # the learning signal end to end: random returns about -100, after 100 iterations about
    # -55 (hidden 64 keeps it under a second); a wrong sign or return drives it down instead
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    fam = NavigationFamily(1)
    policy = MultiHeadPolicy(fam.obs_dim, fam.act_dim, hidden=64)
    algo = Reinforce(cfg(), policy)
    env = AugmentedBatch(fam, np.repeat([[0.4, -0.3]], 16, axis=0), np.arange(fam.obs_dim), rng)
    returns = []
    for _ in range(100):
        ro = collect(env, lambda o: policy.act_numpy(o, 0, rng), fam.horizon)
        returns.append(ro.episode_returns.mean())
        algo.update(ro, 0)
    first, last = np.mean(returns[:5]), np.mean(returns[-5:])
    assert last > first + 25, (first, last)
    assert last > -70


# ---- the named variant algo.baseline=linear ----------------------------------------------------
def test_linear_baseline_variant_weights_by_return_minus_an_independent_fit():
    # kills: the baseline added instead of subtracted, fitted on other targets or features,
    # applied to the default (none) algo, the explained variance not logged
    from dacorl.config import ReinforceConfig

    torch.manual_seed(0)
    policy = MultiHeadPolicy(3, 2, hidden=16)
    ro = make_rollout(h=9, ends=(9, 6, 8, 7, 9, 5), seed=6)
    m, gamma, lr = ro.mask, 0.95, 0.02
    g = returns_to_go(ro.rewards, m, gamma)
    # the features by hand, and ridge least squares by the normal equations
    t = np.repeat(np.arange(9)[:, None], 6, axis=1)[m] / 100.0
    s = ro.obs[m]
    x = np.column_stack([s, s**2, t, t**2, t**3, np.ones(len(t))])
    w = np.linalg.solve(x.T @ x + 1e-5 * np.eye(x.shape[1]), x.T @ g[m])
    adv = g[m] - x @ w

    ref = copy.deepcopy(policy)
    obs = torch.tensor(s, dtype=torch.float32)
    act = torch.tensor(ro.actions[m], dtype=torch.float32)
    loss = -(normal_log_prob(ref, obs, act, 0) * torch.tensor(adv, dtype=torch.float32)).mean()
    grads = torch.autograd.grad(loss, list(ref.parameters()), allow_unused=True)
    with torch.no_grad():
        for p, gr in zip(ref.parameters(), grads, strict=True):
            if gr is not None:
                p -= lr * gr

    variant = ReinforceConfig(name="reinforce", baseline="linear", max_grad_norm=1e9)
    algo = Reinforce(variant, policy)
    logs = algo.update(ro, 0)
    assert_same_params(policy, ref, atol=1e-5)
    assert logs["loss_rl"] == pytest.approx(loss.item(), rel=1e-4)
    ev = 1 - np.var(adv) / np.var(g[m])
    assert logs["baseline_explained_variance"] == pytest.approx(ev, rel=1e-6) and 0 < ev < 1
    # the default is the paper's: no baseline, no extra log
    assert ReinforceConfig(name="reinforce").baseline == "none"
    assert "baseline_explained_variance" not in Reinforce(
        ReinforceConfig(name="reinforce"), MultiHeadPolicy(3, 2, hidden=16)
    ).update(ro, 0)


def test_an_unknown_baseline_is_refused_with_its_allowed_values():
    from dacorl.config import ReinforceConfig

    with pytest.raises(ValueError, match="algo.baseline must be one of: none, linear"):
        Reinforce(ReinforceConfig(name="reinforce", baseline="mean"), MultiHeadPolicy(3, 2))
