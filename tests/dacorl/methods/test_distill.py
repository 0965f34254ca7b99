"""The distillation guard of DaCoRL and Oracle (SPEC 2.4, dacorl.methods.guards.Distillation).

lambda * sum_k E_s[ KL(pi_k(.|s) || pi_k^teacher(.|s)) ], the sum over every head (the trained
one included unless ``distill_current_head`` is false), the teacher frozen at the period start.
The review of issue 13 found a reversed KL that distilled only the current head left the
suite green; each test here names the mutation it catches.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from dacorl.config import AlgoConfig
from dacorl.context import CRPContextDetector, Exploration, OracleContexts, SingleContext
from dacorl.methods.build import make_method
from dacorl.methods.compose import ComposedMethod
from dacorl.rollout import Rollout

torch.set_num_threads(1)

OBS, ACT = 3, 2
# features of four periods: three contexts, then context 1 again (the trained head in the middle)
FEATURES = [(0.0, 0.0, 0.0), (5.0, 0.0, 0.0), (0.0, 5.0, 0.0), (5.0, 0.1, 0.0)]


COMPOSITIONS = {
    "dacorl": ("crp", "expandable", ["distill"]),
    "oracle": ("labels", "expandable", ["distill"]),
    "naive": ("single", "single", []),
}


def config(kd_lambda=1.0, current=True, states=0, head_init="nearest_head", name="dacorl"):
    ctx, heads, guards = COMPOSITIONS[name]
    return OmegaConf.create(
        {
            "method": {
                "name": name,
                "kd_lambda": kd_lambda,
                "distill_current_head": current,
                "distill_states": states,
                "context_model": ctx,
                "heads": heads,
                "guards": guards,
            },
            "algo": OmegaConf.structured(AlgoConfig(name="reinforce", hidden=16)),
            "head_init": {"name": head_init},
            "context": {"alpha": 0.5, "sigma": 0.5},
        }
    )


def expl(x) -> Exploration:
    return Exploration(np.asarray([x], dtype=float), None, 1)


def method_at_period(periods=4, seed=0, **kw) -> ComposedMethod:
    torch.manual_seed(seed)
    m = make_method(config(**kw), OBS, ACT, np.random.default_rng(7))
    for t in range(periods):
        m.start_period(t, expl(FEATURES[t]), 0)
    return m


def distill_loss(m, obs):
    return m.guard("distill").loss(m.layout.policy, m.layout.head, obs)


def perturb_heads(m, scale=0.3):
    """Move every head away from its teacher by a different amount (means and log-stds)."""
    with torch.no_grad():
        for k, h in enumerate(m.layout.policy.heads):
            h.out.bias.add_(scale * (k + 1) * torch.tensor([1.0, -0.5]))
            h.fc.weight.mul_(1 + 0.1 * (k + 1))
            h.log_std.add_(0.2 * (k + 1) * torch.tensor([1.0, -1.0]))


def head_dist(policy, k, obs):
    h = torch.relu(obs @ policy.trunk.weight.T + policy.trunk.bias)
    hd = policy.heads[k]
    mean = torch.relu(h @ hd.fc.weight.T + hd.fc.bias) @ hd.out.weight.T + hd.out.bias
    return torch.distributions.Normal(mean, hd.log_std.exp().expand_as(mean))


def kl_per_head(m, obs, reverse=False):
    """E_s KL(pi_k || pi_k^teacher) of each head, by torch.distributions."""
    out = []
    with torch.no_grad():
        for k in range(m.layout.policy.num_heads):
            p, q = head_dist(m.layout.policy, k, obs), head_dist(m.guard("distill").teacher, k, obs)
            if reverse:
                p, q = q, p
            out.append(torch.distributions.kl_divergence(p, q).sum(-1).mean().item())
    return np.array(out)


def test_setup_has_three_heads_and_trains_the_middle_one():
    m = method_at_period()
    assert m.layout.policy.num_heads == 3 and m.layout.head == 1 and m.assignments == [0, 1, 2, 1]


def test_all_heads_are_distilled_the_current_one_included_by_default():
    # kills: the current head dropped by default, only the current head, a head left out
    m = method_at_period(current=True)
    perturb_heads(m)
    obs = torch.randn(40, OBS)
    per_head = kl_per_head(m, obs)
    assert (per_head > 1e-3).all()
    loss, logs = distill_loss(m, obs)
    assert logs["loss_distill"] == pytest.approx(per_head.sum(), rel=1e-5)
    assert loss.item() == pytest.approx(per_head.sum(), rel=1e-5)


def test_distill_current_head_false_excludes_exactly_the_trained_head():
    m = method_at_period(current=False)
    perturb_heads(m)
    obs = torch.randn(40, OBS)
    per_head = kl_per_head(m, obs)
    _, logs = distill_loss(m, obs)
    assert logs["loss_distill"] == pytest.approx(per_head[0] + per_head[2], rel=1e-5)


def test_a_lone_trained_head_with_current_excluded_gives_a_zero_loss():
    m = method_at_period(periods=2, current=False)
    m.start_period(2, expl(FEATURES[0]), 0)  # context 0 again: head 0 trained, head 1 kept
    assert m.layout.head == 0 and m.layout.policy.num_heads == 2
    m2 = method_at_period(periods=1, current=False)
    # one head, the trained one, excluded: nothing to distil
    m2.guard("distill").teacher = m2.layout.policy
    loss, logs = distill_loss(m2, torch.randn(5, OBS))
    assert loss.item() == 0.0 and logs == {"loss_distill": 0.0}
    assert loss.shape == ()


def test_kl_direction_is_student_against_teacher():
    # kills: KL(teacher || student) instead of KL(student || teacher)
    m = method_at_period()
    perturb_heads(m, scale=0.8)
    obs = torch.randn(40, OBS)
    forward, reverse = kl_per_head(m, obs), kl_per_head(m, obs, reverse=True)
    assert abs(forward.sum() - reverse.sum()) > 0.05 * forward.sum()  # the case tells them apart
    _, logs = distill_loss(m, obs)
    assert logs["loss_distill"] == pytest.approx(forward.sum(), rel=1e-5)


def test_states_are_averaged_and_heads_summed():
    # kills: sum over states, mean over heads
    m = method_at_period()
    perturb_heads(m)
    obs = torch.randn(7, OBS)
    _, logs7 = distill_loss(m, obs)
    _, logs14 = distill_loss(m, torch.cat([obs, obs]))
    assert logs14["loss_distill"] == pytest.approx(logs7["loss_distill"], rel=1e-5)


@pytest.mark.parametrize("lam", [0.3, 0.01, 0.0])
def test_lambda_scales_the_loss_not_the_logged_kl(lam):
    m = method_at_period(kd_lambda=lam)
    perturb_heads(m)
    obs = torch.randn(20, OBS)
    total = kl_per_head(m, obs).sum()
    loss, logs = distill_loss(m, obs)
    assert loss.item() == pytest.approx(lam * total, rel=1e-5, abs=1e-12)
    assert logs["loss_distill"] == pytest.approx(total, rel=1e-5)


def test_teacher_is_frozen_no_gradient_reaches_it_and_it_does_not_move():
    # kills: the teacher sharing the policy's tensors, a teacher that trains, one not refreshed
    m = method_at_period(kd_lambda=1.0)
    snapshot = [p.detach().clone() for p in m.guard("distill").teacher.parameters()]
    assert m.guard("distill").teacher is not m.layout.policy
    assert all(not p.requires_grad for p in m.guard("distill").teacher.parameters())
    teacher = m.guard("distill").teacher
    assert all(
        t.data_ptr() != p.data_ptr()
        for t, p in zip(teacher.parameters(), m.layout.policy.parameters(), strict=True)
    )
    perturb_heads(m)
    loss, _ = distill_loss(m, torch.randn(20, OBS))
    loss.backward()
    assert all(p.grad is None for p in m.guard("distill").teacher.parameters())
    assert all(
        h.out.bias.grad is not None and h.out.bias.grad.abs().sum() > 0
        for h in m.layout.policy.heads
    )
    rng = np.random.default_rng(0)
    for _ in range(3):
        logs = m.update(rollout(m, rng))
        assert logs["loss_distill"] > 0
    for t, s in zip(m.guard("distill").teacher.parameters(), snapshot, strict=True):
        assert torch.equal(t, s)


def test_teacher_is_the_network_at_the_period_start_expansion_included():
    m = method_at_period(periods=2)  # period 1 opened head 1: the teacher has it
    assert m.guard("distill").teacher.num_heads == 2
    _, logs = distill_loss(m, torch.randn(10, OBS))
    assert logs["loss_distill"] == pytest.approx(0.0, abs=1e-7)
    perturb_heads(m)
    m.start_period(2, expl(FEATURES[2]), 0)  # a new period: a fresh teacher of the moved net
    assert m.guard("distill").teacher.num_heads == 3
    _, logs = distill_loss(m, torch.randn(10, OBS))
    assert logs["loss_distill"] == pytest.approx(0.0, abs=1e-7)


def test_the_first_period_trains_without_a_teacher():
    m = method_at_period(periods=1)
    assert m.guard("distill").teacher is None
    logs = m.update(rollout(m, np.random.default_rng(0)))
    assert "loss_distill" not in logs
    m.start_period(1, expl(FEATURES[1]), 0)
    assert "loss_distill" in m.update(rollout(m, np.random.default_rng(0)))


def test_distillation_pulls_the_heads_back_to_the_teacher():
    # the gradient's sign: descending the loss lowers the KL
    m = method_at_period()
    perturb_heads(m)
    obs = torch.randn(30, OBS)
    before = kl_per_head(m, obs).sum()
    opt = torch.optim.SGD(m.layout.policy.parameters(), lr=0.05)
    for _ in range(20):
        opt.zero_grad()
        distill_loss(m, obs)[0].backward()
        opt.step()
    assert kl_per_head(m, obs).sum() < 0.7 * before


def test_distill_states_subsamples_with_the_method_rng():
    # kills: the subsample ignored, drawn with replacement or from another generator
    m = method_at_period(states=5)
    perturb_heads(m)
    obs = torch.randn(20, OBS)
    idx = np.random.default_rng(7).choice(20, 5, replace=False)
    want = kl_per_head(m, obs[torch.from_numpy(idx)]).sum()
    _, logs = distill_loss(m, obs)
    assert logs["loss_distill"] == pytest.approx(want, rel=1e-5)
    m1 = method_at_period(states=1)  # one state is a subsample too
    perturb_heads(m1)
    idx = np.random.default_rng(7).choice(20, 1, replace=False)
    _, logs = distill_loss(m1, obs)
    assert logs["loss_distill"] == pytest.approx(
        kl_per_head(m1, obs[torch.from_numpy(idx)]).sum(), rel=1e-5
    )
    # as many states as asked for or fewer: all of them, no draw
    for n in (0, 20, 50):
        m2 = method_at_period(states=n)
        perturb_heads(m2)
        state = m2.guard("distill").rng.bit_generator.state
        _, logs = distill_loss(m2, obs)
        assert logs["loss_distill"] == pytest.approx(kl_per_head(m2, obs).sum(), rel=1e-5)
        assert m2.guard("distill").rng.bit_generator.state == state


def test_the_registry_compositions_wire_the_pieces():
    rngs = [np.random.default_rng(i) for i in range(3)]
    d, o, n = (
        make_method(config(name=name), OBS, ACT, r)
        for name, r in zip(("dacorl", "oracle", "naive"), rngs, strict=True)
    )
    assert d.guard("distill").rng is rngs[0] and d.layout.rng is rngs[0]
    assert isinstance(d.contexts.model, CRPContextDetector)
    assert isinstance(o.contexts.model, OracleContexts) and o.contexts.labelled
    assert isinstance(n.contexts.model, SingleContext) and n.guards == []
    assert d.name == "dacorl" and d.layout.policy.hidden == 16 and d.layout.head == 0
    assert d.guard("distill").teacher is None and d.guard("distill").kd_lambda == 1.0
    assert (d.layout.mode, o.layout.mode, n.layout.mode) == ("expandable", "expandable", "single")
    assert d.contexts.model.alpha == 0.5 and d.contexts.model.sigma == 0.5
    assert d.uses_features and o.uses_features and not n.uses_features
    with pytest.raises(KeyError):
        n.guard("distill")


def rollout(m, rng, h=6, b=4) -> Rollout:
    obs = rng.normal(size=(h, b, OBS))
    act = np.stack([m.act(obs[t], rng) for t in range(h)])
    mask = np.ones((h, b), dtype=bool)
    return Rollout(obs, act, rng.normal(size=(h, b)), mask, obs[-1])
