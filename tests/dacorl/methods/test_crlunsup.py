"""CRL-Unsup + EWC (SPEC 4): detector, Fisher, anchors, penalty, and smoke runs."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import torch
from support import smoke_dirs

from dacorl.config import compose_config
from dacorl.methods import make_method as make_registered_method
from dacorl.methods.compose import ComposedMethod
from dacorl.methods.crlunsup import (
    EWCAnchors,
    RewardShiftDetector,
    diagonal_fisher,
    ewc_penalty,
    family_value,
    robust_threshold,
)
from dacorl.methods.schemas import CRLUnsupConfig
from dacorl.policy import MultiHeadPolicy
from dacorl.rollout import Rollout
from dacorl.tracking import read_mcap

OBS, ACT, H, B = 4, 2, 5, 4  # navigation Type I's augmented observation and action sizes


@pytest.fixture(autouse=True)
def _one_thread(one_thread):  # conftest's, for every test here
    yield


def make_cfg(*overrides: str):
    return compose_config(
        [
            "env=navigation_type1",
            "method=crlunsup_ewc",
            "algo.hidden=16",
            "method.long_window=10",
            "method.short_window=3",
            "method.cooldown=10",
            "method.threshold=-3",
            "method.lambda_ewc=0.5",
            *overrides,
        ]
    )


class CRLUnsupEWC:
    """CRL-Unsup, the composition reward_shift x single x [ewc], with its pieces' state under
    the names these tests use (the method itself for everything else)."""

    def __init__(self, cfg, obs_dim: int, act_dim: int, rng: np.random.Generator):
        self.method = make_registered_method(cfg, obs_dim, act_dim, rng)

    def __getattr__(self, key):
        return getattr(self.method, key)

    policy = property(lambda self: self.method.layout.policy)
    detector = property(lambda self: self.method.contexts.detector)
    ewc = property(lambda self: self.method.guard("ewc"))
    threshold = property(lambda self: self.detector.threshold)
    lambda_ewc = property(lambda self: self.ewc.lambda_ewc)
    history = property(lambda self: self.ewc.history)
    last_pair = property(lambda self: self.ewc.last_pair)
    consolidations = property(lambda self: self.ewc.consolidations)
    consolidated_batches = property(lambda self: self.ewc.consolidated_batches)
    segment = property(lambda self: self.method.contexts.segment)
    detected_shifts = property(lambda self: self.method.contexts.detected_shifts)


def make_method(*overrides: str, seed: int = 0) -> CRLUnsupEWC:
    torch.manual_seed(seed)
    m = CRLUnsupEWC(make_cfg(*overrides), OBS, ACT, np.random.default_rng(0))
    m.start_period(0, None, 0)
    return m


def batch(ret: float, rng: np.random.Generator) -> Rollout:
    """A batch of B full episodes with fresh random states and actions, mean return ``ret``."""
    obs = rng.normal(size=(H, B, OBS))
    act = rng.normal(scale=0.5, size=(H, B, ACT))
    rew = np.zeros((H, B))
    rew[0] = ret + rng.normal(scale=0.1, size=B)  # rewards early: returns-to-go all nonzero
    rew[0] += ret - rew[0].mean()  # exactly mean ``ret``
    return Rollout(obs, act, rew, np.ones((H, B), dtype=bool), obs[-1])


def steps(ro: Rollout) -> tuple[torch.Tensor, torch.Tensor]:
    return (
        torch.from_numpy(ro.obs[ro.mask].astype(np.float32)),
        torch.from_numpy(ro.actions[ro.mask].astype(np.float32)),
    )


def per_step_reference(policy: MultiHeadPolicy, params, obs, act) -> list[torch.Tensor]:
    """The textbook diagonal Fisher: a loop over steps of d log pi(a|s) / d theta, squared."""
    ref = MultiHeadPolicy(policy.obs_dim, policy.act_dim, hidden=policy.hidden)
    with torch.no_grad():
        for p, v in zip(ref.parameters(), params, strict=True):
            p.copy_(v)
    out = [torch.zeros_like(p) for p in ref.parameters()]
    for i in range(len(obs)):
        g = torch.autograd.grad(
            ref.log_prob(obs[i : i + 1], act[i : i + 1], 0).sum(), list(ref.parameters())
        )
        for o, gi in zip(out, g, strict=True):
            o += gi.pow(2)
    return [o / len(obs) for o in out]


def run_stream(method: CRLUnsupEWC, returns, seed: int = 1):
    """Feed batches of the given mean returns; keep each batch and the parameters (a
    snapshot taken before its update) that collected it, and each update's losses."""
    rng = np.random.default_rng(seed)
    batches, thetas, losses = [None], [None], [None]  # 1-based: update n trains on batch n
    for r in returns:
        ro = batch(r, rng)
        thetas.append([p.detach().clone() for p in method.policy.parameters()])
        batches.append(ro)
        losses.append(method.update(ro))
    return batches, thetas, losses


def assert_lists_close(a, b, **kw):
    for x, y in zip(a, b, strict=True):
        torch.testing.assert_close(x, y, **kw)


def differs(a, b) -> bool:
    return any(not torch.allclose(x, y) for x, y in zip(a, b, strict=True))


# ---- the Fisher ------------------------------------------------------------------------------
def test_fisher_is_the_per_step_squared_gradient_of_log_pi_at_the_given_parameters():
    torch.manual_seed(0)
    pol = MultiHeadPolicy(OBS, ACT, hidden=16)
    # parameters that are not the policy's own (a snapshot), with a non-zero log-std
    params = [p.detach() + 0.3 * torch.randn_like(p) for p in pol.parameters()]
    obs, act = torch.randn(40, OBS), 0.5 * torch.randn(40, ACT)
    fisher = diagonal_fisher(pol, params, obs, act)
    ref = per_step_reference(pol, params, obs, act)
    assert_lists_close(fisher, ref, rtol=1e-4, atol=1e-7)
    assert all((f >= 0).all() for f in fisher) and all(f.abs().sum() > 0 for f in fisher)
    # not the Fisher at the policy's current parameters, nor the square of the mean gradient
    assert differs(fisher, diagonal_fisher(pol, [p.detach() for p in pol.parameters()], obs, act))
    at = _loaded(pol, params)
    mean_g = torch.autograd.grad(at.log_prob(obs, act, 0).mean(), list(at.parameters()))
    assert differs(fisher, [g.pow(2) for g in mean_g])


def _loaded(pol, params):
    ref = MultiHeadPolicy(pol.obs_dim, pol.act_dim, hidden=pol.hidden)
    with torch.no_grad():
        for p, v in zip(ref.parameters(), params, strict=True):
            p.copy_(v)
    return ref


def test_fisher_of_a_gaussian_mean_bias_in_closed_form():
    # d log N(a; mu, sigma) / d mu_bias = (a - mu) / sigma^2 per step: its mean square is known
    torch.manual_seed(1)
    pol = MultiHeadPolicy(OBS, ACT, hidden=16)
    params = [p.detach().clone() for p in pol.parameters()]
    names = [n for n, _ in pol.named_parameters()]
    params[names.index("heads.0.log_std")] = torch.tensor([-1.0, 0.5])
    obs, act = torch.randn(30, OBS), torch.randn(30, ACT)
    fisher = dict(zip(names, diagonal_fisher(pol, params, obs, act), strict=True))
    mean = _loaded(pol, params).dist_params(obs, 0)[0].detach()
    var = torch.exp(2 * torch.tensor([-1.0, 0.5]))
    torch.testing.assert_close(
        fisher["heads.0.out.bias"], ((act - mean) / var).pow(2).mean(0), rtol=1e-5, atol=0
    )
    z2 = ((act - mean) / var.sqrt()).pow(2)
    torch.testing.assert_close(
        fisher["heads.0.log_std"], (z2 - 1).pow(2).mean(0), rtol=1e-5, atol=0
    )


# ---- which batch, which parameters -----------------------------------------------------------
@pytest.mark.parametrize("drop,fires_at", [(-20.0, 31), (-10.0, 32)])
def test_consolidation_uses_the_last_batch_before_the_drop_and_its_parameters(drop, fires_at):
    # long 10, short 3, threshold -3: a drop to -20 fires on its first batch (31), a drop to
    # -10 on its second (32); either way the drop began at batch 31 and batch 30 is consolidated
    m = make_method()
    batches, thetas, _ = run_stream(m, [0.0] * 30 + [drop] * 5)
    assert m.detected_shifts == [fires_at] and m.consolidations == 1
    assert m.consolidated_batches == [30]
    fisher, anchor = m.last_pair
    # theta* is the snapshot that collected batch 30, not the current parameters nor those
    # that collected the first post-drop batch
    assert_lists_close(anchor, thetas[30], rtol=0, atol=0)
    assert differs(anchor, list(m.policy.parameters()))
    assert differs(anchor, thetas[31])
    # F is the log-probability Fisher of batch 30 at theta*, not of the post-drop batch
    assert_lists_close(
        fisher, per_step_reference(m.policy, thetas[30], *steps(batches[30])), rtol=1e-4, atol=1e-7
    )
    assert differs(fisher, diagonal_fisher(m.policy, thetas[31], *steps(batches[31])))
    assert differs(fisher, diagonal_fisher(m.policy, thetas[fires_at], *steps(batches[fires_at])))


def test_fisher_does_not_see_returns():
    # the same states and actions with other rewards: the same Fisher (at the same theta*)
    m1 = make_method("algo.lr=0")
    m2 = make_method("algo.lr=0")
    _, thetas, _ = run_stream(m1, [0.0] * 30 + [-20.0] * 2)
    rng = np.random.default_rng(1)
    for r in [0.0] * 30 + [-20.0] * 2:  # scaled returns, same drop pattern
        ro = batch(r, rng)
        ro.rewards[0] *= 7.0
        m2.update(ro)
    assert m1.consolidated_batches == m2.consolidated_batches == [30]
    assert_lists_close(m1.last_pair[0], m2.last_pair[0], rtol=1e-6, atol=0)


def test_reinforce_and_ppo_store_the_same_fisher():
    # lr 0: the parameters never move, so both algorithms see the same theta* and batches; the
    # Fisher must then be identical (no returns, advantages or surrogate in it)
    reinforce = make_method("algo=reinforce", "algo.lr=0", "algo.hidden=16")
    ppo = make_method("algo=ppo", "algo.lr=0", "algo.hidden=16")
    ppo.policy.load_state_dict(reinforce.policy.state_dict())
    batches, thetas, _ = run_stream(reinforce, [0.0] * 30 + [-20.0] * 3)
    run_stream(ppo, [0.0] * 30 + [-20.0] * 3)
    assert reinforce.consolidated_batches == ppo.consolidated_batches == [30]
    assert_lists_close(reinforce.last_pair[0], ppo.last_pair[0], rtol=0, atol=0)
    assert_lists_close(
        ppo.last_pair[0],
        per_step_reference(ppo.policy, thetas[30], *steps(batches[30])),
        rtol=1e-4,
        atol=1e-7,
    )


# ---- the penalty -----------------------------------------------------------------------------
def test_ewc_penalty_matches_hand_computation():
    p = [torch.tensor([1.0, 2.0]), torch.tensor([[3.0]])]
    pairs = [
        (
            [torch.tensor([0.5, 2.0]), torch.tensor([[1.0]])],
            [torch.tensor([0.0, 1.0]), torch.tensor([[1.0]])],
        ),
        (
            [torch.tensor([1.0, 0.0]), torch.tensor([[0.25]])],
            [torch.tensor([2.0, 5.0]), torch.tensor([[0.0]])],
        ),
    ]
    # pair 1: 0.5*1 + 2*1 + 1*4 = 6.5; pair 2: 1*1 + 0*9 + 0.25*9 = 3.25
    assert ewc_penalty(p, pairs, 0.1).item() == pytest.approx(0.1 * (6.5 + 3.25))
    assert ewc_penalty(p, [], 0.1).item() == 0.0
    merged = EWCAnchors()
    for f, a in pairs:
        merged.add(f, a)
    assert merged.count == 2
    assert merged.penalty(p, 0.1).item() == pytest.approx(0.1 * (6.5 + 3.25), rel=1e-6)
    # the gradient by hand: 2 lambda sum_k F_k (theta - theta*_k)
    q = [t.clone().requires_grad_(True) for t in p]
    g = torch.autograd.grad(merged.penalty(q, 0.1), q)
    torch.testing.assert_close(g[0], 0.2 * torch.tensor([0.5 * 1 + 1 * -1, 2 * 1 + 0 * -3]))
    torch.testing.assert_close(g[1], 0.2 * torch.tensor([[1 * 2 + 0.25 * 3]]))


def test_merged_penalty_equals_the_sum_over_pairs_value_and_gradient():
    torch.manual_seed(2)
    shapes = [(5, 3), (5,), (2,)]
    pairs = [
        (
            [torch.rand(s) * (s != (2,)) for s in shapes],  # some zero Fisher entries
            [torch.randn(s) for s in shapes],
        )
        for _ in range(4)
    ]
    merged = EWCAnchors()
    for f, a in pairs:
        merged.add(f, a)
    theta = [torch.randn(s, requires_grad=True) for s in shapes]
    want, got = ewc_penalty(theta, pairs, 0.7), merged.penalty(theta, 0.7)
    assert got.item() == pytest.approx(want.item(), rel=1e-5)
    assert_lists_close(
        torch.autograd.grad(got, theta), torch.autograd.grad(want, theta), rtol=1e-5, atol=1e-6
    )


def test_penalty_joins_the_loss_from_the_update_after_the_detection():
    m = make_method()
    _, thetas, losses = run_stream(m, [0.0] * 30 + [-20.0] * 3)
    assert m.detected_shifts == [31]
    assert all("loss_ewc" not in losses[n] for n in range(1, 32))
    fisher, anchor = m.last_pair
    # update 32 starts from theta_32: its penalty is lambda * sum F (theta_32 - theta*)^2
    want = 0.5 * sum(
        (f * (t - a).pow(2)).sum() for f, t, a in zip(fisher, thetas[32], anchor, strict=True)
    )
    assert want > 0
    assert losses[32]["loss_ewc"] == pytest.approx(want.item(), rel=1e-5)


# ---- the detector ----------------------------------------------------------------------------
def test_shift_detector_fires_once_at_a_drop_not_on_noise():
    rng = np.random.default_rng(0)
    det = RewardShiftDetector(long_window=50, short_window=6, threshold=-3.0, cooldown=50)
    stream = np.concatenate(
        [
            -10 + rng.normal(0, 1.0, 300),  # converged: noise only
            -25 + rng.normal(0, 1.0, 30),  # the task changed
            np.linspace(-25, -10, 100) + rng.normal(0, 1.0, 100),
        ]
    )
    fired = [i for i, r in enumerate(stream) if det.push(r)]
    assert len(fired) == 1
    assert 300 <= fired[0] <= 303  # within a few updates of the drop
    assert fired[0] - det.onset == 300  # the drop began at entry 300


def test_shift_detector_stays_quiet_on_long_noise():
    rng = np.random.default_rng(3)
    det = RewardShiftDetector(long_window=50, short_window=6, threshold=-3.0, cooldown=50)
    assert not any(det.push(r) for r in rng.normal(0, 1.0, 5000))


def test_shift_detector_rearms_for_a_second_shift_but_not_during_cooldown():
    det = RewardShiftDetector(long_window=10, short_window=2, threshold=-3.0, cooldown=30)
    stream = [0.0] * 20 + [-10.0] * 5 + [0.0] * 10 + [-10.0] * 5 + [0.0] * 40 + [-10.0] * 5
    fired, onsets = [], []
    for i, r in enumerate(stream):
        if det.push(r):
            fired.append(i)
            onsets.append(i - det.onset)
    # the second drop (at 35) comes 15 updates after the first: inside the cool-down
    assert fired == [20, 80] and onsets == [20, 80]


def test_onset_is_the_first_short_window_entry_below_the_pre_drop_level():
    det = RewardShiftDetector(long_window=10, short_window=4, threshold=-3.0, cooldown=10)
    # pre-drop level 0, bar -3: a mild -2 (above the bar), then the drop to -8
    stream = [0.0] * 8 + [-2.0, -8.0, -8.0, -8.0]
    fired = [i for i, r in enumerate(stream) if det.push(r)]
    assert fired == [11]  # diff = -6.5 - (-2.6) = -3.9
    assert fired[0] - det.onset == 9  # the first -8; the -2 before it is the last pre-drop


def test_robust_threshold():
    rng = np.random.default_rng(4)
    noise = rng.normal(0, 2.0, 20000)
    assert robust_threshold(noise, 5) == pytest.approx(-10.0, rel=0.03)
    # a minority of large excursions barely moves it
    dirty = np.concatenate([noise, np.full(2000, -40.0)])
    assert robust_threshold(dirty, 5) == pytest.approx(-10.0, rel=0.2)
    assert robust_threshold(np.array([np.nan, 1.0, -1.0, 1.0, -1.0]), 2) == pytest.approx(
        -2 * 1.4826
    )


# ---- config ----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "env,family", [("navigation_type2", "navigation"), ("hopper", "locomotion")]
)
def test_yaml_and_schema_carry_the_same_chosen_values(env, family):
    cfg = compose_config([f"env={env}", "method=crlunsup_ewc"])
    schema = CRLUnsupConfig().per_family
    assert set(cfg.method.per_family) == set(schema) == {"navigation", "locomotion"}
    for fam, v in schema.items():
        assert cfg.method.per_family[fam].threshold == v.threshold
        assert cfg.method.per_family[fam].lambda_ewc == v.lambda_ewc
    m = CRLUnsupEWC(cfg, OBS, ACT, np.random.default_rng(0))  # null overrides: the family's
    assert (m.threshold, m.lambda_ewc) == (schema[family].threshold, schema[family].lambda_ewc)


# ---- the detector's edges (each test pins a boundary a one-token change would move) -----------
def fire_points(det: RewardShiftDetector, stream) -> list[tuple[int, int]]:
    """(push index, index of the entry where the drop began) of each detection."""
    out = []
    for i, r in enumerate(stream):
        if det.push(r):
            out.append((i, i - det.onset))
    return out


def test_detector_window_bounds_and_their_message():
    # short == 1 and short == long are legal: the bounds are inclusive on both sides
    for long_w, short_w in [(4, 1), (3, 3), (1, 1)]:
        det = RewardShiftDetector(long_w, short_w, -1.0, 0)
        assert (det.long.maxlen, det.short.maxlen) == (long_w, short_w)
    for long_w, short_w in [(4, 0), (4, 5)]:
        with pytest.raises(ValueError) as e:
            RewardShiftDetector(long_w, short_w, -1.0, 0)
        assert str(e.value) == f"need 1 <= short_window <= long_window (got {short_w}, {long_w})"


def test_detector_starts_armed_with_no_onset_and_fires_on_the_first_full_window():
    det = RewardShiftDetector(long_window=4, short_window=2, threshold=-1.0, cooldown=50)
    assert det.onset is None and np.isnan(det.diff)
    # no excursion above the threshold ever arms it: it is armed from the start, and the
    # cool-down does not hold back the first detection
    assert [det.push(r) for r in [0.0, 0.0, -10.0]] == [False, False, False]
    assert np.isnan(det.diff)  # the long window is not full yet: no diff
    assert det.push(-10.0)
    assert det.diff == -5.0 and det.onset == 1  # short [-10, -10], long mean -5; drop at the 3rd


def test_detector_cooldown_is_exactly_cooldown_updates():
    # long 2, short 1: diff = (x_n - x_{n-1}) / 2, so a step down by more than 2 is below -1
    det = RewardShiftDetector(long_window=2, short_window=1, threshold=-1.0, cooldown=3)
    # fire at 1; back up at 2 (re-armed); down at 3, only 2 updates later: held back;
    # still going down at 4, 3 updates later: fires; at 5 it is disarmed
    assert fire_points(det, [0.0, -10.0, 0.0, -10.0, -20.0, -30.0]) == [(1, 1), (4, 4)]


def test_detector_fires_once_per_excursion_and_rearms_at_exactly_the_threshold():
    det = RewardShiftDetector(long_window=2, short_window=1, threshold=-1.0, cooldown=0)
    # 1: diff -5 fires; 2: diff -5 again, the same excursion: quiet; 3: diff exactly -1 (= the
    # threshold, i.e. not below it) re-arms; 4: diff -5 is a new shift
    diffs, fired = [], []
    for r in [0.0, -10.0, -20.0, -22.0, -32.0]:
        fired.append(det.push(r))
        diffs.append(det.diff)
    assert fired == [False, True, False, False, True]
    assert diffs[1:] == [-5.0, -5.0, -1.0, -5.0]


@pytest.mark.parametrize(
    "long_w,short_w,threshold,stream,want",
    [
        # pre-drop level 0, bar -3: the -4 is below the bar (not the whole long window's mean
        # -2.8 + threshold), so the drop began there
        (10, 4, -3.0, [0.0] * 8 + [-4.0, -8.0, -8.0, -8.0], [(11, 8)]),
        # an entry exactly at the bar is not below it: the drop began at the first -8
        (10, 4, -3.0, [0.0] * 8 + [-3.0, -8.0, -8.0, -8.0], [(11, 9)]),
        # short == long: no older entries, no pre-drop level; diff is always 0, below a positive
        # threshold: fires at the first full window, onset the short window's first entry
        (3, 3, 1.0, [0.0, 0.0, 0.0, 0.0], [(2, 0)]),
        # older [0, 0], bar 1: no short entry is below it (diff 0.5 < 1 all the same); the
        # fallback is the short window's first entry
        (4, 2, 1.0, [0.0, 0.0, 1.0, 1.0], [(3, 2)]),
    ],
)
def test_onset_edges(long_w, short_w, threshold, stream, want):
    det = RewardShiftDetector(long_w, short_w, threshold, cooldown=10)
    assert fire_points(det, stream) == want


def test_robust_threshold_is_the_spread_about_the_median():
    # median 12, absolute deviations [2, 1, 0, 1, 2]: MAD 1
    assert robust_threshold([10.0, 11.0, 12.0, 13.0, 14.0], 2) == pytest.approx(-2 * 1.4826)
    rng = np.random.default_rng(5)
    noise = rng.normal(0, 2.0, 2000)
    assert robust_threshold(noise + 100.0, 5) == pytest.approx(robust_threshold(noise, 5))


# ---- the Fisher, the penalty: edges and contracts ----------------------------------------------
def per_step_reference_head(policy, params, obs, act, head):
    ref = MultiHeadPolicy(
        policy.obs_dim, policy.act_dim, hidden=policy.hidden, num_heads=len(policy.heads)
    )
    with torch.no_grad():
        for p, v in zip(ref.parameters(), params, strict=True):
            p.copy_(v)
    out = [torch.zeros_like(p) for p in ref.parameters()]
    for i in range(len(obs)):
        g = torch.autograd.grad(
            ref.log_prob(obs[i : i + 1], act[i : i + 1], head).sum(),
            list(ref.parameters()),
            allow_unused=True,
        )
        for o, gi in zip(out, g, strict=True):
            if gi is not None:
                o += gi.pow(2)
    return [o / len(obs) for o in out]


def test_fisher_of_each_head_of_a_two_head_policy_and_of_a_one_step_batch():
    torch.manual_seed(3)
    pol = MultiHeadPolicy(OBS, ACT, hidden=8)
    pol.add_head()
    names = [n for n, _ in pol.named_parameters()]
    params = [p.detach() + 0.3 * torch.randn_like(p) for p in pol.parameters()]
    obs, act = torch.randn(12, OBS), 0.5 * torch.randn(12, ACT)
    for head in (0, 1):
        for n in (12, 1):  # a one-step batch: the mean over 1 step, not over max(1, 2)
            fisher = diagonal_fisher(pol, params, obs[:n], act[:n], head)
            assert_lists_close(
                fisher,
                per_step_reference_head(pol, params, obs[:n], act[:n], head),
                rtol=1e-4,
                atol=1e-7,
            )
            other = f"heads.{1 - head}."
            for name, f in zip(names, fisher, strict=True):
                assert (f.abs().sum() == 0) == name.startswith(other), name


def test_fisher_rejects_parameters_not_aligned_with_the_policy():
    pol = MultiHeadPolicy(OBS, ACT, hidden=8)
    params = [p.detach() for p in pol.parameters()]
    obs, act = torch.randn(5, OBS), torch.randn(5, ACT)
    with pytest.raises(ValueError):
        diagonal_fisher(pol, params[:-1], obs, act)


def test_penalties_of_a_single_tensor_parameter_list():
    p = [torch.tensor([1.0, 2.0])]
    f, a = [torch.tensor([0.5, 2.0])], [torch.tensor([0.0, 1.0])]
    # 0.5 * 1 + 2 * 1 = 2.5
    assert ewc_penalty(p, [(f, a)], 0.1).item() == pytest.approx(0.25)
    merged = EWCAnchors()
    merged.add(f, a)
    assert merged.penalty(p, 0.1).item() == pytest.approx(0.25)


def test_misaligned_lists_raise_instead_of_dropping_terms():
    p = [torch.ones(2), torch.ones(3)]
    f, a = [torch.ones(2), torch.ones(3)], [torch.zeros(2), torch.zeros(3)]
    with pytest.raises(ValueError):
        ewc_penalty(p, [(f[:1], a)], 1.0)  # a Fisher with a tensor missing
    with pytest.raises(ValueError):
        EWCAnchors().add(f, a[:1])  # an anchor with a tensor missing
    merged = EWCAnchors()
    merged.add(f, a)
    with pytest.raises(ValueError):
        merged.penalty(p[:1], 1.0)  # parameters with a tensor missing


def test_empty_anchors_hold_nothing():
    e = EWCAnchors()
    assert (e.count, e.weight, e.centre, e.const) == (0, [], [], 0.0)


# ---- the method's defaults, state and interface (in process) ---------------------------------
def test_family_value_and_its_message():
    table = {"navigation": -4.2, "locomotion": -59.0}
    assert family_value(table, "locomotion", None, "threshold") == -59.0
    assert family_value(table, "atari", -1.5, "threshold") == -1.5  # an override needs no default
    with pytest.raises(ValueError) as e:
        family_value(table, "atari", None, "threshold")
    assert str(e.value) == (
        "method.threshold has no default for env.family='atari' (defaults: "
        "navigation, locomotion); set method.threshold or add the family"
    )


@pytest.mark.parametrize("key,other", [("threshold", "lambda_ewc"), ("lambda_ewc", "threshold")])
def test_an_unknown_family_names_the_missing_key(key, other):
    cfg = make_cfg("env.family=atari", f"method.{key}=null", f"method.{other}=0.5")
    with pytest.raises(
        ValueError, match=re.escape(f"method.{key} has no default for env.family='atari'")
    ):
        CRLUnsupEWC(cfg, OBS, ACT, np.random.default_rng(0))


def test_a_new_method_from_the_registry_and_its_initial_state():
    cfg = make_cfg("method.threshold=-7.5", "algo.hidden=12")
    for m in (CRLUnsupEWC(cfg, OBS, ACT, np.random.default_rng(0)),):
        assert isinstance(m.method, ComposedMethod) and m.name == "crlunsup_ewc"
        assert [g.name for g in m.guards] == ["ewc"] and m.layout.mode == "single"
        assert m.ewc.trigger == "shift" and m.uses_features is False
        assert (m.policy.obs_dim, m.policy.act_dim, m.policy.hidden) == (OBS, ACT, 12)
        # the overrides, not the family's defaults (-4.2, 0.001)
        assert (m.threshold, m.lambda_ewc, m.detector.threshold) == (-7.5, 0.5, -7.5)
        assert (m.detector.long.maxlen, m.detector.short.maxlen, m.detector.cooldown) == (10, 3, 10)
        assert m.history.maxlen == 4  # s + 1 batches: the onset's predecessor is at most s back
        assert m.last_pair is None and m.detected_shifts == [] and m.consolidated_batches == []
        assert (m.segment, m.num_contexts, m.consolidations) == (0, 1, 0)
        assert m.context_state() == {"num_contexts": 1, "consolidations": 0}
        assert m.start_period(0, None, 3) == 0 and m.assignments == [0]


def test_act_select_and_act_selected_use_the_one_network():
    m = make_method()
    obs = np.random.default_rng(2).normal(size=(6, OBS))
    np.testing.assert_array_equal(
        m.act(obs, np.random.default_rng(7)), m.policy.act_numpy(obs, 0, np.random.default_rng(7))
    )
    for det in (False, True):
        got = m.act_selected(obs, np.zeros(6, dtype=int), np.random.default_rng(7), det)
        np.testing.assert_array_equal(
            got, m.policy.act_numpy(obs, 0, np.random.default_rng(7), det)
        )
    mean = m.policy.act_numpy(obs, 0, np.random.default_rng(7), True)
    assert not np.allclose(
        m.act_selected(obs, np.zeros(6, dtype=int), np.random.default_rng(7), False), mean
    )
    keys = m.select(None, np.array([3, 1, 2, 0]))
    np.testing.assert_array_equal(keys, [0, 0, 0, 0])
    assert np.issubdtype(keys.dtype, np.integer)


FISHER_NOTE = (
    "per-step E[(grad log pi(a|s))^2], last batch before the drop, at the parameters "
    "that collected it"
)


def test_update_bookkeeping_over_two_detections():
    # long 10, short 3, threshold -3, cooldown 10: drops at 31 and at 46, 15 updates apart
    m = make_method()
    returns = [0.0] * 30 + [-20.0] * 10
    _, _, losses = run_stream(m, returns)
    assert m.start_period(1, None, 0) == 1  # the period after a detection is in segment 1
    more = [-20.0] * 5 + [-40.0] * 2
    batches, _, losses2 = run_stream(m, more, seed=2)
    losses += losses2[1:]
    returns += more
    assert m.detected_shifts == [31, 46] and m.consolidated_batches == [30, 45]
    assert (m.segment, m.num_contexts, m.consolidations) == (2, 3, 2)
    assert m.assignments == [1, 2]  # each detection relabels the period it happened in
    # diff is logged from the first full long window on, and it is mean(short) - mean(long)
    assert all("reward_diff" not in losses[n] for n in range(1, 10))
    for n in range(10, len(returns) + 1):
        want = np.mean(returns[n - 3 : n]) - np.mean(returns[n - 10 : n])
        assert losses[n]["reward_diff"] == pytest.approx(want, abs=1e-9)
    assert m.events == [
        (
            "shift",
            "reward shift detected: diff -4.667 < threshold -3; segment 1; drop began at "
            "batch 31; consolidation 1 on batch 30",
        ),
        (
            "shift",
            "reward shift detected: diff -4.667 < threshold -3; segment 2; drop began at "
            "batch 46; consolidation 2 on batch 45",
        ),
    ]
    assert m.context_state() == {"num_contexts": 3, "consolidations": 2}
    s = m.summary_extra()
    assert s == {
        "detected_shifts": [31, 46],
        "consolidations": 2,
        "consolidated_batches": [30, 45],
        "crlunsup": {
            "threshold": -3.0,
            "lambda_ewc": 0.5,
            "long_window": 10,
            "short_window": 3,
            "cooldown": 10,
            "fisher": FISHER_NOTE,
        },
    }
    assert type(s["consolidations"]) is int
    s["detected_shifts"].append(0)  # a copy, not the method's own list
    assert m.detected_shifts == [31, 46]
    # the last s + 1 batches, their valid steps as float32, with the updates that trained on them
    assert [h[0] for h in m.history] == [44, 45, 46, 47]
    obs, act = steps(batches[-1])
    torch.testing.assert_close(m.history[-1][2], obs, rtol=0, atol=0)
    torch.testing.assert_close(m.history[-1][3], act, rtol=0, atol=0)


def test_consolidation_when_the_onset_is_the_short_windows_first_entry():
    # the smoke runs' setting, in process: threshold 100 puts every entry below the bar, so
    # the drop "began" at the short window's first entry (batch 3) and batch 2 is consolidated
    m = make_method(
        "method.long_window=4", "method.short_window=2", "method.cooldown=2", "method.threshold=100"
    )
    _, thetas, losses = run_stream(m, [0.0] * 6)
    assert m.detected_shifts == [4] and m.consolidated_batches == [2]
    assert_lists_close(m.last_pair[1], thetas[2], rtol=0, atol=0)
    assert "loss_ewc" not in losses[4] and losses[5]["loss_ewc"] >= 0


def test_consolidation_falls_back_to_the_oldest_batch_kept():
    # short == long == 3, threshold 1: fires at update 3 with the onset at batch 1; there is no
    # batch 0, so batch 1 (the oldest kept, not one beyond the history) is consolidated
    m = make_method("method.long_window=3", "method.short_window=3", "method.threshold=1")
    _, thetas, _ = run_stream(m, [0.0] * 3)
    assert m.detected_shifts == [3] and m.consolidated_batches == [1]
    assert_lists_close(m.last_pair[1], thetas[1], rtol=0, atol=0)


# ---- through the runner ----------------------------------------------------------------------
@pytest.fixture(scope="module")
def smoke_runs(tmp_path_factory):
    """One smoke run per algorithm: a threshold no diff can stay above gives exactly one
    detection, at the 4th update (when the long window of 4 is full)."""
    runs = {
        algo: [
            "tracking.rerun=false",
            "method=crlunsup_ewc",
            f"algo={algo}",
            "method.long_window=4",
            "method.short_window=2",
            "method.cooldown=2",
            "method.threshold=100",
        ]
        for algo in ("reinforce", "ppo")
    }
    return smoke_dirs(tmp_path_factory.mktemp("crlunsup"), runs)


@pytest.mark.parametrize("algo", ["reinforce", "ppo"])
def test_smoke_crlunsup_ewc(smoke_runs, algo):
    out = smoke_runs[algo]
    s = json.loads((out / "summary.json").read_text())
    topics, _ = read_mcap(out / "metrics.mcap")
    assert np.isfinite(s["R_bar_ave"]) and s["algo"] == algo
    assert s["assumes"] == {"task_labels": False, "num_contexts": False}
    assert s["detected_shifts"] == [4]
    # threshold 100 puts every entry below the bar: the onset is the short window's first
    # entry (batch 3), so batch 2 is consolidated
    assert s["consolidations"] == 1 and isinstance(s["consolidations"], int)
    assert s["consolidated_batches"] == [2]
    assert s["num_contexts"] == 2 and s["context_assignments"] == [1, 1, 1, 1, 1, 1]
    assert s["episodes"]["context_detection"] == 0  # no exploration: rewards only
    shifts = [e for e in topics["/event"] if e["kind"] == "shift"]
    assert [e["global_iteration"] for e in shifts] == [4]
    train = topics["/train"]
    assert "loss_ewc" not in train[4 - 1] and train[5 - 1]["loss_ewc"] >= 0
    assert topics["/summary"][0]["consolidations"] == 1
