import numpy as np
import pytest
import torch
from compose_helpers import multihead
from omegaconf import OmegaConf

from dacorl.config import AlgoConfig
from dacorl.context import CRPContextDetector, explore
from dacorl.envs.navigation import NavigationFamily
from dacorl.policy import MultiHeadPolicy, gaussian_kl, gaussian_log_prob


def heads_equal(a, b):
    return all(torch.equal(x, y) for x, y in zip(a.parameters(), b.parameters(), strict=True))


def test_plain_network_shape():
    p = MultiHeadPolicy(4, 2)
    shapes = {n: tuple(t.shape) for n, t in p.named_parameters()}
    assert shapes == {
        "trunk.weight": (200, 4),
        "trunk.bias": (200,),
        "heads.0.fc.weight": (200, 200),
        "heads.0.fc.bias": (200,),
        "heads.0.out.weight": (2, 200),
        "heads.0.out.bias": (2,),
        "heads.0.log_std": (2,),
    }
    assert torch.equal(p.heads[0].log_std, torch.zeros(2))


def test_numpy_acting_matches_torch_forward():
    torch.manual_seed(0)
    p = MultiHeadPolicy(5, 3)
    p.add_head()
    obs = np.random.default_rng(0).normal(size=(7, 5))
    keys = np.array([0, 1, 1, 0, 1, 0, 0])
    got = p.act_numpy(obs, keys, None, deterministic=True)
    with torch.no_grad():
        t = torch.from_numpy(obs.astype(np.float32))
        want = np.where(
            keys[:, None] == 0, p.dist_params(t, 0)[0].numpy(), p.dist_params(t, 1)[0].numpy()
        )
    assert np.allclose(got, want, atol=1e-5)
    # the numpy views follow in-place optimiser updates
    with torch.no_grad():
        p.heads[1].out.bias.add_(1.0)
    assert np.allclose(
        p.act_numpy(obs, 1, None, True),
        want * 0 + (p.dist_params(torch.from_numpy(obs.astype(np.float32)), 1)[0].detach().numpy()),
        atol=1e-5,
    )


def test_sampled_actions_have_the_head_std():
    p = MultiHeadPolicy(2, 2)
    with torch.no_grad():
        p.heads[0].log_std.fill_(np.log(0.3))
    obs = np.zeros((20000, 2))
    a = p.act_numpy(obs, 0, np.random.default_rng(0))
    mean = p.act_numpy(obs[:1], 0, None, True)
    assert np.allclose(a.std(axis=0), 0.3, atol=0.01)
    assert np.allclose(a.mean(axis=0), mean[0], atol=0.01)


def test_gaussian_log_prob_matches_torch_distributions():
    mean, log_std = torch.randn(6, 3), torch.randn(3) * 0.3
    a = torch.randn(6, 3)
    want = torch.distributions.Normal(mean, log_std.exp()).log_prob(a).sum(-1)
    assert torch.allclose(gaussian_log_prob(mean, log_std, a), want, atol=1e-5)


def test_kl_zero_against_identical_teacher_positive_otherwise():
    mean, log_std = torch.randn(5, 2), torch.randn(2)
    assert torch.allclose(gaussian_kl(mean, log_std, mean, log_std), torch.zeros(5), atol=1e-6)
    kl = gaussian_kl(mean + 0.1, log_std, mean, log_std + 0.2)
    assert (kl > 0).all()
    p = torch.distributions.Normal(mean + 0.1, log_std.exp())
    q = torch.distributions.Normal(mean, (log_std + 0.2).exp())
    assert torch.allclose(kl, torch.distributions.kl_divergence(p, q).sum(-1), atol=1e-5)


def method_cfg(head_init: str, kd_lambda: float = 1.0):
    return OmegaConf.create(
        {
            "method": {
                "name": "dacorl",
                "kd_lambda": kd_lambda,
                "distill_current_head": True,
                "distill_states": 0,
            },
            "algo": OmegaConf.structured(AlgoConfig(name="reinforce")),
            "head_init": {"name": head_init},
        }
    )


class FixedContexts(CRPContextDetector):
    """A detector whose centroids are set by hand, to test head choice."""

    def __init__(self, cents):
        super().__init__(alpha=1.0, sigma=1.0)
        self._cents = np.asarray(cents, dtype=float)
        self._k = 0

    @property
    def centroids(self):
        return self._cents[: self._k]

    @property
    def num_contexts(self):
        return self._k

    def assign(self, x):
        self._k += 1
        return self._k - 1


def build(head_init, cents=((0, 0), (5, 5), (0.2, 0.1), (4, 4))):
    torch.manual_seed(0)
    m = multihead(
        method_cfg(head_init),
        4,
        2,
        FixedContexts(cents),
        expandable=True,
        distill=True,
        rng=np.random.default_rng(0),
    )
    for t in range(len(cents)):
        m.start_period(t, None, 0)
        with torch.no_grad():  # make heads distinguishable
            for p in m.layout.policy.heads[t].parameters():
                p.add_(float(t + 1))
    return m


def test_nearest_head_copies_the_head_of_the_nearest_centroid():
    torch.manual_seed(0)
    m = multihead(
        method_cfg("nearest_head"),
        4,
        2,
        FixedContexts([(0, 0), (5, 5), (4.5, 4.0)]),
        expandable=True,
        distill=True,
        rng=np.random.default_rng(0),
    )
    m.start_period(0, None, 0)
    m.start_period(1, None, 0)
    with torch.no_grad():
        m.layout.policy.heads[1].out.bias.fill_(7.0)
    m.start_period(2, None, 0)
    assert m.layout.policy.num_heads == 3
    heads = m.layout.policy.heads
    assert heads_equal(heads[2], heads[1])  # (4.5, 4) is nearest (5, 5)
    assert not heads_equal(heads[2], heads[0])


def test_random_init_copies_no_head():
    m2 = build("random")
    h0 = [p - 1.0 for p in m2.layout.policy.heads[0].parameters()]
    h1 = [p - 2.0 for p in m2.layout.policy.heads[1].parameters()]
    assert not all(torch.allclose(a, b) for a, b in zip(h0[:-1], h1[:-1], strict=True))


@pytest.mark.parametrize("strategy", ["random_head"])
def test_random_head_source_is_an_existing_head(strategy):
    torch.manual_seed(0)
    m = multihead(
        method_cfg(strategy),
        4,
        2,
        FixedContexts([(0, 0)] * 6),
        expandable=True,
        distill=True,
        rng=np.random.default_rng(3),
    )
    m.start_period(0, None, 0)
    sources = []
    for t in range(1, 6):
        before = [tuple(p.clone() for p in h.parameters()) for h in m.layout.policy.heads]
        m.start_period(t, None, 0)
        new = tuple(m.layout.policy.heads[-1].parameters())
        match = [
            j
            for j, b in enumerate(before)
            if all(torch.equal(x, y) for x, y in zip(b, new, strict=True))
        ]
        assert match, "a random_head copy must equal one existing head"
        sources.append(match[0])
        with torch.no_grad():
            for p in m.layout.policy.heads[-1].parameters():
                p.add_(float(t))
    assert len(set(sources)) > 1  # uniformly chosen, not always the same


def test_distillation_is_zero_at_period_start_and_grows_as_heads_move():
    torch.manual_seed(0)
    m = multihead(
        method_cfg("nearest_head"),
        4,
        2,
        FixedContexts([(0, 0), (3, 3)]),
        expandable=True,
        distill=True,
        rng=np.random.default_rng(0),
    )
    m.start_period(0, None, 0)
    distill = m.guard("distill")
    assert distill.teacher is None  # the first task trains from scratch
    assert distill.loss_fn(m.layout) is None
    m.start_period(1, None, 0)
    distill_loss = distill.loss_fn(m.layout)
    obs = torch.randn(64, 4)
    loss, logs = distill_loss(obs)
    assert logs["loss_distill"] == pytest.approx(0.0, abs=1e-7)
    with torch.no_grad():
        m.layout.policy.trunk.weight.add_(0.05)
    loss, logs = distill_loss(obs)
    assert logs["loss_distill"] > 0 and loss.requires_grad


def test_features_are_mean_augmented_observations():
    fam = NavigationFamily(1)
    params = np.array([[0.3, -0.2], [-0.4, 0.1]])
    perm = np.array([2, 0, 3, 1])
    ex = explore(fam, params, perm, 4, np.random.default_rng(0))
    assert ex.features.shape == (2, 4)
    # parameters are constant within a task: their permuted slots equal the params
    inv = np.argsort(perm)
    raw_and_params = ex.features[:, inv]
    assert np.allclose(raw_and_params[:, 2:], params)
    r = ex.task_rollout(1)
    visited = np.concatenate([r.obs[r.mask], r.last_obs])
    assert np.allclose(visited.mean(axis=0), ex.features[1])


# ---- the batched and numpy paths agree with the plain forward (issue 13) ---------------------
def plain_mean(p, obs, k):
    """Head k's Gaussian mean written out from the weights."""
    h = torch.relu(obs @ p.trunk.weight.T + p.trunk.bias)
    hd = p.heads[k]
    return torch.relu(h @ hd.fc.weight.T + hd.fc.bias) @ hd.out.weight.T + hd.out.bias


def three_heads():
    torch.manual_seed(0)
    p = MultiHeadPolicy(3, 2, hidden=8, num_heads=3)
    with torch.no_grad():
        for k, h in enumerate(p.heads):
            h.log_std.fill_(0.1 * (k + 1))
            h.out.bias.add_(float(k))
    return p


def test_heads_forward_matches_each_head_in_the_order_asked():
    # kills: the batched matmuls transposed, the biases or the ReLU dropped, heads reordered
    p = three_heads()
    obs = torch.randn(5, 3)
    means, log_stds = p.heads_forward(p.features(obs), [2, 0])
    assert means.shape == (2, 5, 2) and log_stds.shape == (2, 2)
    for i, k in enumerate([2, 0]):
        assert torch.allclose(means[i], plain_mean(p, obs, k), atol=1e-6)
        assert torch.equal(log_stds[i], p.heads[k].log_std)
    m, s = p.dist_params(obs, 1)
    assert torch.allclose(m, plain_mean(p, obs, 1), atol=1e-6) and s is p.heads[1].log_std
    m2, _ = p.dist_params(obs, 1, h=p.features(obs))
    assert torch.equal(m, m2)
    assert torch.allclose(
        p.log_prob(obs, torch.zeros(5, 2), 2),
        gaussian_log_prob(plain_mean(p, obs, 2), p.heads[2].log_std, torch.zeros(5, 2)),
    )


def test_stochastic_actions_are_mean_plus_each_rows_std_times_the_generator_noise():
    # kills: the std of another head, noise drawn from another generator or shape
    p = three_heads()
    obs = np.random.default_rng(0).normal(size=(6, 3))
    keys = np.array([1, 1, 0, 2, 2, 0])
    mean = p.act_numpy(obs, keys, None, True)
    assert mean.dtype == np.float64
    a = p.act_numpy(obs, keys, np.random.default_rng(5))
    noise = np.random.default_rng(5).standard_normal((6, 2))
    std = np.exp(0.1 * (keys + 1))[:, None]
    assert np.allclose(a, mean + std * noise, atol=1e-5)
    one = p.act_numpy(obs, 2, np.random.default_rng(5))
    assert np.allclose(one, p.act_numpy(obs, 2, None, True) + np.exp(0.3) * noise, atol=1e-5)


def test_numpy_acting_matches_torch_for_every_key_order():
    p = three_heads()
    obs = np.random.default_rng(1).normal(size=(8, 3))
    t = torch.tensor(obs, dtype=torch.float32)
    with torch.no_grad():
        per_head = [plain_mean(p, t, k).numpy() for k in range(3)]
    for keys in ([0, 0, 1, 1, 2, 2, 2, 2], [2, 1, 0, 2, 1, 0, 0, 2], [1] * 8, [2, 0] * 4):
        keys = np.array(keys)
        want = np.stack([per_head[k][i] for i, k in enumerate(keys)])
        assert np.allclose(p.act_numpy(obs, keys, None, True), want, atol=1e-5)
    assert np.allclose(p.act_numpy(obs, 1, None, True), per_head[1], atol=1e-5)


def test_add_head_returns_its_index_copies_by_value_and_refreshes_the_views():
    # kills: a stale numpy cache after a new head, a copy sharing its source's tensors
    p = three_heads()
    obs = np.zeros((2, 3))
    p.act_numpy(obs, 0, None, True)  # builds the numpy cache
    k = p.add_head(copy_from=1)
    assert k == 3 and p.num_heads == 4
    assert heads_equal(p.heads[3], p.heads[1])
    assert np.allclose(p.act_numpy(obs, 3, None, True), p.act_numpy(obs, 1, None, True))
    with torch.no_grad():
        p.heads[1].out.bias.add_(1.0)
    assert not heads_equal(p.heads[3], p.heads[1])
    fresh = p.add_head()
    assert fresh == 4 and all(not heads_equal(p.heads[4], p.heads[j]) for j in range(4))
    assert torch.equal(p.heads[4].log_std, torch.zeros(2))
    p.act_numpy(obs, 4, None, True)


def test_refresh_numpy_views_after_tensors_are_replaced():
    p = three_heads()
    obs = np.random.default_rng(2).normal(size=(3, 3))
    p.act_numpy(obs, 0, None, True)
    p.trunk.weight.data = torch.randn_like(p.trunk.weight)  # a new tensor: old views stale
    p.refresh_numpy_views()
    with torch.no_grad():
        want = plain_mean(p, torch.tensor(obs, dtype=torch.float32), 0).numpy()
    assert np.allclose(p.act_numpy(obs, 0, None, True), want, atol=1e-5)


def test_pickled_policy_rebuilds_its_views_on_its_own_tensors():
    import pickle

    p = three_heads()
    obs = np.random.default_rng(3).normal(size=(4, 3))
    before = p.act_numpy(obs, 2, None, True)
    assert p.__getstate__()["_np_cache"] is None
    q = pickle.loads(pickle.dumps(p))
    assert q._np_cache is None
    assert np.allclose(q.act_numpy(obs, 2, None, True), before)
    with torch.no_grad():
        q.heads[2].out.bias.add_(1.0)  # in place, as the optimiser: q's views follow
    assert np.allclose(q.act_numpy(obs, 2, None, True), before + 1.0, atol=1e-5)
    assert np.allclose(p.act_numpy(obs, 2, None, True), before)


def test_default_hidden_size_is_200():
    p = MultiHeadPolicy(4, 2)
    assert p.hidden == 200 and p.num_heads == 1 and (p.obs_dim, p.act_dim) == (4, 2)


def test_gaussian_log_prob_and_kl_on_batched_heads():
    # (H, N, act) means with (H, 1, act) log-stds, as the distillation batches them
    torch.manual_seed(0)
    mean, log_std = torch.randn(2, 5, 3), torch.randn(2, 1, 3) * 0.3
    a = torch.randn(2, 5, 3)
    want = torch.distributions.Normal(mean, log_std.exp()).log_prob(a).sum(-1)
    got = gaussian_log_prob(mean, log_std, a)
    assert got.shape == (2, 5) and torch.allclose(got, want, atol=1e-5)
    mq, sq = torch.randn(2, 5, 3), torch.randn(2, 1, 3) * 0.3
    kl = gaussian_kl(mean, log_std, mq, sq)
    p = torch.distributions.Normal(mean, log_std.exp())
    q = torch.distributions.Normal(mq, sq.exp())
    assert kl.shape == (2, 5)
    assert torch.allclose(kl, torch.distributions.kl_divergence(p, q).sum(-1), atol=1e-5)
