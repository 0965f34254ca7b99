"""LLIRL (SPEC 4, docs/llirl.md): windows of raw observations, the EM/CRP library, the
clustering of a real navigation sequence, and smoke runs through the runner."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from support import smoke_dirs

from dacorl.config import compose_config
from dacorl.context import explore
from dacorl.envs.navigation import NavigationFamily
from dacorl.methods.llirl import (
    ModelLibrary,
    ModelStack,
    cluster_sequence,
    make_windows,
    raw_rollout,
)
from dacorl.metrics import adjusted_rand_index
from dacorl.rollout import Rollout
from dacorl.tasks import build_task_sequence
from dacorl.tracking import read_mcap


def _cfg(*overrides: str):
    return compose_config(["method=llirl", *overrides])


def _library(variant: str, n_in: int = 8, n_out: int = 2, seed: int = 1) -> ModelLibrary:
    return ModelLibrary(
        n_in,
        n_out,
        hidden=200,
        sigma=0.25,
        concentration=1.0,
        lr=1e-3,
        batch=32,
        init_epochs=10,
        shared_pool=8192,
        rng=np.random.default_rng(seed),
        variant=variant,
    )


# ---- data ------------------------------------------------------------------------------------
def test_windows_cover_episodes_and_next_states():
    # 2 episodes: 6 and 4 steps, obs = step index, reward = -step index
    steps, b = 6, 2
    obs = np.arange(steps, dtype=float)[:, None, None].repeat(b, 1)
    mask = np.ones((steps, b), dtype=bool)
    mask[4:, 1] = False
    rew = -obs[..., 0] * mask
    ro = Rollout(obs, np.ones((steps, b, 1)), rew, mask, np.array([[6.0], [4.0]]))
    x, y, cols = make_windows(ro, 4, "both", 1)
    assert cols.tolist() == [0, 1, 0, 0]  # episode 0 has 3 windows, episode 1 one
    # window 0 of episode 0: states 0..3 with actions 1; rewards 0..-3; next states 1..4
    np.testing.assert_allclose(x[0], [0, 1, 1, 1, 2, 1, 3, 1])
    np.testing.assert_allclose(y[0], [0, -1, -2, -3, 1, 2, 3, 4])
    # the last window of episode 0 ends at the episode's final observation (last_obs)
    np.testing.assert_allclose(y[cols == 0][-1][4:], [3, 4, 5, 6])
    assert len(make_windows(ro, 4, "reward", 4)[0]) == 2  # non-overlapping: starts 0 (x2)


@pytest.mark.parametrize("nav_type", [1, 3])
def test_models_see_the_raw_observation_without_task_parameters(nav_type):
    fam = NavigationFamily(nav_type)
    seq = build_task_sequence(
        fam,
        seed=0,
        num_tasks=50,
        cluster_sizes=[12, 12, 12, 14],
        num_unseen=0,
        cluster_std=0.05,
        min_center_distance=0.2,
    )
    assert not np.array_equal(seq.perm, np.arange(fam.obs_dim))  # the parameters are mixed in
    ex = explore(fam, seq.params[:2], seq.perm, 3, np.random.default_rng(0))
    raw = raw_rollout(ex.task_rollout(1), ex.raw_index)
    assert raw.obs.shape[-1] == fam.raw_obs_dim == 2
    np.testing.assert_allclose(raw.obs[0], 0.0)  # every episode starts at the origin
    # the raw observation is the position: it moves by the (clipped) action or stays (puddle)
    step = raw.obs[1:] - raw.obs[:-1]
    act = np.clip(raw.actions[:-1], -0.1, 0.1)
    both = raw.mask[1:]
    moved = np.isclose(step, act).all(-1) | np.isclose(step, 0).all(-1)
    assert moved[both].all()
    # and the other entries of the augmented observation are exactly the task parameters
    rest = ex.task_rollout(1).obs[..., np.setdiff1d(np.arange(fam.obs_dim), ex.raw_index)]
    np.testing.assert_allclose(
        np.sort(rest, -1), np.broadcast_to(np.sort(seq.params[1]), rest.shape)
    )


def _nav_windows(family, params, perm, seed, target):
    ex = explore(family, params[None], perm, 16, np.random.default_rng(seed))
    x, y, _ = make_windows(raw_rollout(ex.task_rollout(0), ex.raw_index), 4, target)
    return torch.from_numpy(x), torch.from_numpy(y)


@pytest.mark.parametrize("nav_type,target", [(1, "reward"), (3, "both")])
def test_llirl_model_likelihood_higher_on_its_own_task(nav_type, target, one_thread):
    """A model trained (LLIRL's nominal training) on a task explains fresh episodes of it
    better than a task of another cluster. (Type II is left out: from its start in the corner
    random episodes rarely meet a puddle, and the two likelihoods differ by ~0.005 per window,
    docs/llirl.md.)"""
    torch.manual_seed(0)
    fam = NavigationFamily(nav_type)
    seq = build_task_sequence(
        fam,
        seed=0,
        num_tasks=50,
        cluster_sizes=[12, 12, 12, 14],
        num_unseen=0,
        cluster_std=0.05,
        min_center_distance=0.2,
    )
    a = 0
    b = int(np.flatnonzero(seq.labels != seq.labels[a])[0])  # a task of another cluster
    xa, ya = _nav_windows(fam, seq.params[a], seq.perm, 1, target)
    xb, yb = _nav_windows(fam, seq.params[b], seq.perm, 2, target)
    xa2, ya2 = _nav_windows(fam, seq.params[a], seq.perm, 3, target)  # fresh data of task a
    model = ModelStack.init(1, xa.shape[1], ya.shape[1], 200)
    rng = np.random.default_rng(0)
    for _ in range(10):
        model.fit(xa, ya, [1e-3], 32, rng.permutation(len(xa)))
    own = model.log_likelihood(xa2, ya2, 0.25)[0]
    other = model.log_likelihood(xb, yb, 0.25)[0]
    assert own > other + 0.2


# ---- the library -----------------------------------------------------------------------------
def _synthetic_task(c: int, rng: np.random.Generator, n: int = 600):
    """Windows of a task of cluster c: targets are one of three clearly different functions."""
    x = rng.uniform(-1, 1, size=(n, 8)).astype(np.float32)
    funcs = [
        lambda v: np.zeros((len(v), 2)),
        lambda v: np.stack([v[:, 0], v[:, 1]], 1) + 1.0,
        lambda v: np.stack([-v[:, 2], v[:, 3]], 1) - 1.0,
    ]
    y = funcs[c](x) + rng.normal(0, 0.05, size=(n, 2))
    return x, y.astype(np.float32)


def test_stacked_adam_is_torch_adam_per_model(one_thread):
    """ModelStack.fit: model k follows torch's Adam on the MSE at its own learning rate."""
    torch.manual_seed(0)
    x, y = _synthetic_task(1, np.random.default_rng(0), n=200)
    xt, yt = torch.from_numpy(x), torch.from_numpy(y)
    stack = ModelStack.init(2, 8, 2, 16)
    order = np.random.default_rng(1).permutation(len(x))
    lrs = [3e-4, 1e-3]
    refs = []
    for k in range(2):
        net = torch.nn.Sequential(
            torch.nn.Linear(8, 16),
            torch.nn.ReLU(),
            torch.nn.Linear(16, 16),
            torch.nn.ReLU(),
            torch.nn.Linear(16, 2),
        )
        with torch.no_grad():
            for lin, j in zip((net[0], net[2], net[4]), (0, 2, 4), strict=True):
                lin.weight.copy_(stack.params[j][k].T)
                lin.bias.copy_(stack.params[j + 1][k, 0])
        opt = torch.optim.Adam(net.parameters(), lr=lrs[k])
        for i in range(0, len(order), 32):
            idx = torch.from_numpy(order[i : i + 32])
            loss = torch.nn.functional.mse_loss(net(xt[idx]), yt[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
        refs.append(net)
    stack.fit(xt, yt, np.array(lrs), 32, order)
    for k, net in enumerate(refs):
        for lin, j in zip((net[0], net[2], net[4]), (0, 2, 4), strict=True):
            torch.testing.assert_close(
                stack.params[j][k], lin.weight.detach().T, rtol=1e-4, atol=1e-6
            )
            torch.testing.assert_close(
                stack.params[j + 1][k, 0], lin.bias.detach(), rtol=1e-4, atol=1e-6
            )


def test_llirl_em_crp_recovers_synthetic_clusters(one_thread):
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    labels = [0, 1, 2, 0, 1, 2, 2, 0, 1, 0, 2, 1, 0, 1, 2]
    lib = _library("product")
    z = [lib.assign(*_synthetic_task(c, rng))[0] for c in labels]
    # A new cluster starts from the shared model of the tasks seen so far: at task 1 that is
    # a model of task 0 alone, as cluster 0's is, and the tie can send task 1 (another
    # function) to cluster 0, whose model then follows it. From task 1 on every label is
    # right and each function has its own cluster. (The original variant, with the mean over
    # windows, is not reliable even here: ARI 0.25-0.52 over three seeds.)
    assert lib.num_clusters == 3
    assert adjusted_rand_index(labels[1:], z[1:]) == pytest.approx(1.0)
    assert sum(lib.counts) == len(labels) and sorted(lib.counts) == [4.0, 5.0, 6.0]
    # test-time inference agrees with the training labels on fresh tasks of each function
    own = {c: z[len(labels) - 1 - labels[::-1].index(c)] for c in range(3)}  # latest label
    for c in range(3):
        x, y = _synthetic_task(c, rng)
        assert lib.infer(x, y) == own[c]
    xs, ys = zip(*(_synthetic_task(c, rng) for c in range(3)), strict=True)
    keys = lib.infer_many(
        np.concatenate(xs), np.concatenate(ys), np.repeat(np.arange(3), 600), 3, cache := {}
    )
    assert keys.tolist() == [own[c] for c in range(3)] and len(cache) == 3


def test_em_step_is_the_posterior_weighted_m_step(one_thread):
    """One task on a library of a few models: the E-step posterior is CRP prior x likelihood,
    and each model moves by one epoch of Adam at lr x its posterior (here computed again)."""
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    lib = _library("original")
    for c in (0, 1, 1, 1):
        lib.assign(*_synthetic_task(c, rng))
    counts = list(lib.counts)
    assert len(set([*counts, 1.0])) > 1, counts  # a CRP prior that is not uniform
    x, y = _synthetic_task(1, rng)
    xt, yt = torch.from_numpy(x), torch.from_numpy(y)
    k = lib.num_clusters
    models, shared = lib.models.select(list(range(k))), lib.shared.select([0])
    ll = ModelStack.concat([models, shared]).log_likelihood(xt, yt, 0.25)
    # mean over windows of N(residual; 0, 0.25^2 I), by hand for the new-cluster candidate
    res = (shared.forward(xt)[0] - yt).double()
    dens = torch.exp(-(res**2).sum(1) / (2 * 0.25**2)) / (2 * np.pi * 0.25**2)
    assert ll[k] == pytest.approx(float(torch.log(dens.mean())), abs=1e-6)
    prior = np.array([*counts, 1.0]) / (sum(counts) + 1.0)  # CRP, concentration 1
    log_post = np.log(prior) + ll
    post = np.exp(log_post - log_post.max())
    post /= post.sum()
    order_rng = np.random.default_rng(7)
    lib.rng = np.random.default_rng(7)  # the M-step's epoch order is its first draw
    z, added = lib.assign(x, y)
    np.testing.assert_allclose(lib.last["posterior"], post, rtol=1e-6)
    # the reference: the new cluster joins iff it is the MAP; every library model gets one
    # epoch of Adam at 1e-3 x its posterior (renormalised over the library); the label is the
    # argmax likelihood after it (a new cluster that loses the label is dropped)
    n = k + 1 if post.argmax() == k else k
    ref = ModelStack.concat([models, shared]).select(list(range(n)))
    w = post[:n] / post[:n].sum()
    ref.fit(xt, yt, (1e-3 * w).astype(np.float32), 32, order_rng.permutation(len(x)))
    ll_after = ref.log_likelihood(xt, yt, 0.25)
    assert z == int(ll_after.argmax())
    assert added == (n == k + 1 and z == k)
    if not added:
        ref = ref.select(list(range(k)))
    for p_lib, p_ref in zip(lib.models.params, ref.params, strict=True):
        torch.testing.assert_close(p_lib, p_ref)
    assert lib.counts == ([*counts, 1.0] if added else [c + (i == z) for i, c in enumerate(counts)])
    np.testing.assert_allclose(lib.last["log_likelihood"], ll_after[: lib.num_clusters])


def test_shared_model_learns_only_the_tasks_seen_so_far(one_thread):
    lib = ModelLibrary(
        8,
        2,
        hidden=16,
        sigma=0.25,
        concentration=1.0,
        lr=1e-3,
        batch=32,
        init_epochs=1,
        shared_pool=100,
        rng=np.random.default_rng(0),
    )
    rng = np.random.default_rng(0)
    for t in range(10):  # task t's windows carry the marker t in the target
        x, _ = _synthetic_task(0, rng, n=50)
        before = lib.pool_seen
        lib.assign(x, np.full((50, 2), float(t), dtype=np.float32))
        assert lib.pool_seen == before + 50  # this task is in the pool only after its EM step
    marks = lib.pool_y[:, 0].numpy().astype(int)
    # a uniform sample of the 500 windows seen: every task is represented, none dominates
    share = np.bincount(marks, minlength=10)
    assert share.sum() == 100 and share.min() >= 3 and share.max() <= 20


# ---- the real task ---------------------------------------------------------------------------
def test_llirl_clusters_navigation_type1(one_thread):
    """The run's clustering of navigation Type I (50 tasks, tasks.seed=0): several clusters of
    several tasks each, agreeing with the generating clusters (the task parameters are not in
    the models' input: with them, one model predicts every task and the library collapses)."""
    out = cluster_sequence(_cfg("env=navigation_type1", "tasks.seed=0"))
    assert out["variant"] == "product" and len(out["assignments"]) == 50
    assert sum(c >= 5 for c in out["counts"]) >= 3, out["counts"]
    assert out["ari"] >= 0.5, out


def test_config_rejects_an_unknown_variant():
    cfg = _cfg("method.variant=nope")
    with pytest.raises(ValueError, match="method.variant must be one of: original, product"):
        cluster_sequence(cfg)


# ---- smoke runs through the runner ----------------------------------------------------------
SMOKES = {
    "llirl_t1": ["method=llirl"],
    "llirl_t3_original": [
        "method=llirl",
        "env=navigation_type3",
        "tasks.num_tasks=3",
        "method.variant=original",
    ],
}


@pytest.fixture(scope="module")
def smoke_runs(tmp_path_factory):
    """The smoke runs, one after the other: {name: run directory}."""
    runs = {name: ["tracking.rerun=false", *args] for name, args in SMOKES.items()}
    return smoke_dirs(tmp_path_factory.mktemp("smoke_llirl"), runs)


@pytest.mark.parametrize("name", list(SMOKES))
def test_smoke_llirl(smoke_runs, name):
    out = smoke_runs[name]
    s = json.loads((out / "summary.json").read_text())
    topics, _ = read_mcap(out / "metrics.mcap")
    assert np.isfinite(s["R_bar_ave"]) and topics["/summary"][0]["R_bar_ave"] == s["R_bar_ave"]
    assert s["assumes"] == {"task_labels": False, "num_contexts": False}
    assert s["llirl"]["target"] == {"llirl_t1": "reward", "llirl_t3_original": "both"}[name]
    assert s["llirl"]["variant"] == {"llirl_t1": "product", "llirl_t3_original": "original"}[name]
    k = s["num_contexts"]
    assert k >= 1 and len(s["context_assignments"]) == len(s["true_contexts"])
    assert all(0 <= z < k for z in s["context_assignments"])
    assert sum(s["llirl"]["cluster_counts"]) == len(s["context_assignments"])
    assert all(0 <= key < k for r in topics["/test"] for key in r["policy_keys"])
    assert len(topics["/period"][-1]["log_likelihood"]) == k
