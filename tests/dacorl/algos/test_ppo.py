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
        loss, _ = clipped_surrogate(
            policy.log_prob(obs, act, 0),
            old_log_prob,
            torch.from_numpy(adv.astype(np.float32)),
            clip,
        )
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
    assert set(logs) >= {
        "loss_rl",
        "loss_total",
        "approx_kl",
        "clip_fraction",
        "entropy",
        "grad_norm",
        "baseline_explained_variance",
        "loss_extra",
    }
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


# ---- the whole update against an independent reference (issue 13) ---------------------------
def reference_ppo(policy, ro, cfg, head=0):
    """PPO as SPEC 3 writes it, step by step, on a copy of ``policy``; returns the copy and
    the last epoch's logs. Independent of the module: explicit return sums, the normal
    equations solved directly, torch.distributions for log-probabilities."""
    import copy

    ref = copy.deepcopy(policy)
    m = ro.mask
    h, b = ro.rewards.shape
    g = np.zeros((h, b))
    for j in range(b):
        n = int(m[:, j].sum())
        for t in range(n):
            g[t, j] = sum(cfg.gamma ** (u - t) * ro.rewards[u, j] for u in range(t, n))
    rows = [
        np.concatenate(
            [ro.obs[t, j], ro.obs[t, j] ** 2, [t / 100, (t / 100) ** 2, (t / 100) ** 3, 1.0]]
        )
        for t in range(h)
        for j in range(b)
        if m[t, j]
    ]
    x, y = np.array(rows), g[m]
    w = np.linalg.solve(x.T @ x + cfg.baseline_ridge * np.eye(x.shape[1]), x.T @ y)
    v = x @ w
    adv = y - v  # GAE with lambda 1 = return minus baseline
    if cfg.normalize_advantages:
        adv = (adv - adv.mean()) / adv.std()
    explained = 1 - np.var(y - v) / np.var(y)
    obs = torch.tensor(ro.obs[m], dtype=torch.float32)
    act = torch.tensor(ro.actions[m], dtype=torch.float32)
    a = torch.tensor(adv, dtype=torch.float32)

    def log_prob(p):
        hd = p.heads[head]
        z = torch.relu(
            torch.relu(obs @ p.trunk.weight.T + p.trunk.bias) @ hd.fc.weight.T + hd.fc.bias
        )
        return (
            torch.distributions.Normal(z @ hd.out.weight.T + hd.out.bias, hd.log_std.exp())
            .log_prob(act)
            .sum(-1)
        )

    with torch.no_grad():
        old = log_prob(ref)
    params = list(ref.parameters())
    opt = (
        torch.optim.Adam(params, lr=cfg.lr)
        if cfg.optimizer == "adam"
        else torch.optim.SGD(params, lr=cfg.lr)
    )
    for _ in range(cfg.epochs):
        rho = torch.exp(log_prob(ref) - old)
        surr = torch.minimum(rho * a, torch.clamp(rho, 1 - cfg.clip, 1 + cfg.clip) * a)
        loss = -surr.mean()
        opt.zero_grad()
        loss.backward()
        norm = torch.sqrt(sum((p.grad**2).sum() for p in params if p.grad is not None))
        if cfg.max_grad_norm > 0 and norm > cfg.max_grad_norm:
            for p in params:
                if p.grad is not None:
                    p.grad *= cfg.max_grad_norm / (norm + 1e-6)
        opt.step()
        with torch.no_grad():
            kl = ((rho - 1) - torch.log(rho)).mean().item()
            frac = ((rho - 1).abs() > cfg.clip).float().mean().item()
    ent = (
        torch.distributions.Normal(
            torch.zeros(policy.act_dim), ref.heads[head].log_std.detach().exp()
        )
        .entropy()
        .sum()
    )
    return ref, {
        "loss_rl": loss.item(),
        "approx_kl": kl,
        "clip_fraction": frac,
        "grad_norm": norm.item(),
        "entropy": ent.item(),
        "baseline_explained_variance": explained,
    }


def assert_same_params(a, b, atol=1e-5):
    for (name, x), y in zip(a.named_parameters(), b.parameters(), strict=True):
        assert torch.allclose(x, y, atol=atol, rtol=1e-4), name


@pytest.mark.parametrize(
    "kw",
    [
        # SGD makes every piece visible in the parameters: a clipped gradient, a moved ratio
        dict(optimizer="sgd", lr=2.0, epochs=4, clip=0.2, max_grad_norm=0.5),
        dict(
            optimizer="sgd",
            lr=0.5,
            epochs=3,
            clip=0.1,
            max_grad_norm=0.0,
            normalize_advantages=False,
        ),
        dict(optimizer="sgd", lr=3.0, epochs=3, clip=0.3, max_grad_norm=2.0),
        # a strong ridge leaves the residuals a non-zero mean: the normalisation must centre them
        dict(optimizer="sgd", lr=2.0, epochs=2, clip=0.2, max_grad_norm=0.5, baseline_ridge=100.0),
        dict(),  # the defaults: Adam 1e-3, 5 epochs, clip 0.2, max_grad_norm 1.0
    ],
)
def test_update_matches_the_reference(kw):
    # kills: the ratio (sign, old log-prob refreshed per epoch), the clip range, min vs max,
    # the advantage sign, its normalisation, the baseline, the epochs, the gradient clip and
    # its switch, every logged quantity
    torch.manual_seed(0)
    policy = MultiHeadPolicy(3, 2, hidden=16)
    ro = make_rollout(h=12, b=4, d=3, seed=5)
    ro.rewards = ro.rewards * 3 + 1.0 * ro.mask  # a non-zero mean: normalisation matters
    cfg = PPOConfig(name="ppo", **kw)
    ref, want = reference_ppo(policy, ro, cfg)
    logs = PPO(cfg, policy).update(ro, 0)
    assert_same_params(policy, ref)
    for k, v in want.items():
        assert logs[k] == pytest.approx(v, rel=1e-4, abs=1e-6), k
    assert logs["loss_total"] == logs["loss_rl"]


def test_reference_cases_exercise_clipping():
    # the reference cases above are only as sharp as the clip is active in them
    torch.manual_seed(0)
    policy = MultiHeadPolicy(3, 2, hidden=16)
    ro = make_rollout(h=12, b=4, d=3, seed=5)
    ro.rewards = ro.rewards * 3 + 1.0 * ro.mask
    cfg = PPOConfig(name="ppo", optimizer="sgd", lr=2.0, epochs=4, clip=0.2, max_grad_norm=0.5)
    _, want = reference_ppo(policy, ro, cfg)
    assert 0.05 < want["clip_fraction"] < 0.95
    assert want["grad_norm"] > cfg.max_grad_norm


def test_gradient_norm_is_clipped_every_epoch():
    # kills: clipping skipped, clipped to another norm, applied after the step
    torch.manual_seed(0)
    policy = MultiHeadPolicy(3, 2, hidden=16)
    ro = make_rollout(h=12, b=4, d=3, seed=6)
    ro.rewards = ro.rewards * 100
    lr, max_norm, epochs = 0.01, 0.1, 3
    cfg = PPOConfig(
        name="ppo",
        optimizer="sgd",
        lr=lr,
        epochs=epochs,
        max_grad_norm=max_norm,
        normalize_advantages=False,
    )
    before = [p.detach().clone() for p in policy.parameters()]
    logs = PPO(cfg, policy).update(ro, 0)
    assert logs["grad_norm"] > 10 * max_norm  # reported before clipping
    step = torch.sqrt(
        sum(((p.detach() - q) ** 2).sum() for p, q in zip(policy.parameters(), before, strict=True))
    )
    # each epoch moves by exactly lr * max_norm; the directions barely change at this lr
    assert lr * max_norm * epochs * 0.9 < step.item() <= lr * max_norm * epochs * 1.0001


def test_default_ppo_clips_the_gradient_norm_at_one():
    assert PPOConfig(name="ppo").max_grad_norm == 1.0  # SPEC 3, LLIRL's clip=True


def test_update_raises_the_log_prob_of_positive_advantage_actions():
    # kills the advantage sign without a reference: two actions at one state, one rewarded
    torch.manual_seed(0)
    policy = MultiHeadPolicy(2, 1, hidden=8)
    obs = np.zeros((1, 2, 2))
    act = np.array([[[0.8], [-0.8]]])
    ro = Rollout(obs, act, np.array([[1.0, -1.0]]), np.ones((1, 2), dtype=bool), obs[0])
    o = torch.zeros(2, 2)
    a = torch.tensor(act[0], dtype=torch.float32)
    before = policy.log_prob(o, a, 0).detach()
    PPO(PPOConfig(name="ppo", optimizer="sgd", lr=0.05), policy).update(ro, 0)
    after = policy.log_prob(o, a, 0).detach()
    assert after[0] > before[0] + 1e-3 and after[1] < before[1] - 1e-3


def test_baseline_predicts_zero_before_any_fit_and_refuses_nan_returns():
    base = LinearFeatureBaseline(1e-5)
    obs = np.ones((4, 2, 3))
    assert np.array_equal(base.predict(obs), np.zeros((4, 2)))
    mask = np.ones((4, 2), dtype=bool)
    with pytest.raises(FloatingPointError):  # a diverged run ends, it is not fitted to zeros
        base.fit(obs, np.full((4, 2), np.nan), mask)
    assert np.array_equal(base.predict(obs), np.zeros((4, 2)))


def test_baseline_fit_ignores_the_steps_past_an_episode_end():
    ro = make_rollout()
    returns = ro.discounted_returns(0.95)
    base = LinearFeatureBaseline(1e-5)
    w = base.fit(ro.obs, returns, ro.mask)
    garbage = ro.obs.copy()
    garbage[~ro.mask] = 1e3
    returns2 = returns.copy()
    returns2[~ro.mask] = -1e3
    assert np.allclose(LinearFeatureBaseline(1e-5).fit(garbage, returns2, ro.mask), w)


def test_baseline_default_ridge_is_llirl_1e_5():
    assert LinearFeatureBaseline().ridge == 1e-5
    assert PPOConfig(name="ppo").baseline_ridge == 1e-5


@pytest.mark.parametrize("scale", [0.0, 0.05])
def test_explained_variance_with_constant_and_small_returns(scale):
    # kills: the zero-variance guard dropped or moved (var 0 -> 0.0, not nan; var < 1 computed)
    torch.manual_seed(0)
    policy = MultiHeadPolicy(3, 2, hidden=16)
    ro = make_rollout(h=12, b=4, d=3, seed=7)
    ro.rewards = ro.rewards * scale
    cfg = PPOConfig(name="ppo", optimizer="sgd", lr=0.1)
    logs = PPO(cfg, policy).update(ro, 0)
    if scale == 0:
        assert logs["baseline_explained_variance"] == 0.0
    else:
        g = ro.discounted_returns(cfg.gamma)[ro.mask]
        assert 0 < g.var() < 1
        _, want = reference_ppo(MultiHeadPolicy(3, 2, hidden=16), ro, cfg)
        assert logs["baseline_explained_variance"] == pytest.approx(
            want["baseline_explained_variance"], rel=1e-4
        )
    assert all(np.isfinite(v) for v in logs.values())


@pytest.mark.parametrize("name", ["ppo", "reinforce"])
def test_training_one_head_leaves_a_head_without_gradient_alone(name):
    # L_RL reaches the trunk and the trained head only; with Adam a zeroed (not None) gradient
    # would still move the other head by its momentum. kills zero_grad(set_to_none=False)
    from dacorl.algos.reinforce import Reinforce
    from dacorl.config import AlgoConfig

    if name == "ppo":
        algo_cls, cfg = PPO, PPOConfig(name="ppo")
    else:
        algo_cls, cfg = Reinforce, AlgoConfig(name="reinforce", optimizer="adam", lr=1e-3)
    torch.manual_seed(0)
    policy = MultiHeadPolicy(3, 2, hidden=16, num_heads=2)
    algo = algo_cls(cfg, policy)
    ro = make_rollout(h=12, b=4, d=3, seed=8)
    algo.update(ro, 0)  # head 0 now has optimiser state
    head0 = [p.detach().clone() for p in policy.heads[0].parameters()]
    trunk = policy.trunk.weight.detach().clone()
    algo.update(ro, 1)
    assert all(torch.equal(p, q) for p, q in zip(policy.heads[0].parameters(), head0, strict=True))
    assert not torch.equal(policy.trunk.weight, trunk)


def test_baseline_fit_refuses_non_finite_data_instead_of_hanging():
    from dacorl.algos.ppo import LinearFeatureBaseline

    obs = np.ones((5, 2, 3))
    obs[2, 1, 0] = np.inf
    with pytest.raises(FloatingPointError, match="non-finite"):
        LinearFeatureBaseline().fit(obs, np.ones((5, 2)), np.ones((5, 2), dtype=bool))
