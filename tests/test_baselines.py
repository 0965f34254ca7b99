"""The three baselines of SPEC 4: CRL-Unsup + EWC, CDKD and LLIRL."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from dacorl.context import explore
from dacorl.envs.navigation import NavigationFamily
from dacorl.methods.cdkd import SequentialKMeans
from dacorl.methods.crlunsup import RewardShiftDetector, ewc_penalty
from dacorl.methods.llirl import ModelLibrary, ModelStack, make_windows
from dacorl.metrics import adjusted_rand_index
from dacorl.rollout import Rollout
from dacorl.tasks import build_task_sequence
from dacorl.tracking import read_mcap

ROOT = Path(__file__).resolve().parent.parent


# ---- CRL-Unsup -------------------------------------------------------------------------------
def test_ewc_penalty_matches_hand_computation():
    p = [torch.tensor([1.0, 2.0]), torch.tensor([[3.0]])]
    pairs = [([torch.tensor([0.5, 2.0]), torch.tensor([[1.0]])],
              [torch.tensor([0.0, 1.0]), torch.tensor([[1.0]])]),
             ([torch.tensor([1.0, 0.0]), torch.tensor([[0.25]])],
              [torch.tensor([2.0, 5.0]), torch.tensor([[0.0]])])]
    # pair 1: 0.5*1 + 2*1 + 1*4 = 6.5; pair 2: 1*1 + 0*9 + 0.25*9 = 3.25
    assert ewc_penalty(p, pairs, 0.1).item() == pytest.approx(0.1 * (6.5 + 3.25))
    assert ewc_penalty(p, [], 0.1).item() == 0.0


def test_shift_detector_fires_once_at_a_drop_not_on_noise():
    rng = np.random.default_rng(0)
    det = RewardShiftDetector(long_window=50, short_window=6, threshold=-3.0, cooldown=50)
    stream = np.concatenate([-10 + rng.normal(0, 1.0, 300),  # converged: noise only
                             -25 + rng.normal(0, 1.0, 30),   # the task changed
                             np.linspace(-25, -10, 100) + rng.normal(0, 1.0, 100)])
    fired = [i for i, r in enumerate(stream) if det.push(r)]
    assert len(fired) == 1
    assert 300 <= fired[0] <= 303  # within a few updates of the drop


def test_shift_detector_rearms_for_a_second_shift_but_not_during_cooldown():
    det = RewardShiftDetector(long_window=10, short_window=2, threshold=-3.0, cooldown=30)
    stream = [0.0] * 20 + [-10.0] * 5 + [0.0] * 10 + [-10.0] * 5 + [0.0] * 40 + [-10.0] * 5
    fired = [i for i, r in enumerate(stream) if det.push(r)]
    # the second drop (at 35) comes 15 updates after the first: inside the cool-down
    assert fired == [20, 80]


# ---- CDKD ------------------------------------------------------------------------------------
def test_sequential_kmeans_on_a_hand_made_stream():
    km = SequentialKMeans(2)
    stream = [[0.0, 0.0], [10.0, 0.0], [1.0, 0.0], [9.0, 2.0], [2.0, 0.0], [4.0, 0.0]]
    z = [km.assign(np.array(x)) for x in stream]
    # seeds 0, 1; then nearest: (1,0)->0, (9,2)->1, (2,0)->0, (4,0)->0 (centre 1 at (9.5,1))
    assert z == [0, 1, 0, 1, 0, 0]
    # centre 0: running mean of (0,0), (1,0), (2,0), (4,0) = (1.75, 0); centre 1: of its two
    np.testing.assert_allclose(km.centroids, [[1.75, 0.0], [9.5, 1.0]])
    np.testing.assert_allclose(km.counts, [4, 2])
    assert km.num_contexts == 2 and km.infer(np.array([8.0, 0.0])) == 1


# ---- LLIRL -----------------------------------------------------------------------------------
@pytest.fixture
def one_thread():
    """One torch thread, as the runner uses (dacorl.threads): several times faster here."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _synthetic_task(c: int, rng: np.random.Generator, n: int = 600):
    """Windows of a task of cluster c: targets are one of three clearly different functions."""
    x = rng.uniform(-1, 1, size=(n, 8)).astype(np.float32)
    funcs = [lambda v: np.zeros((len(v), 2)), lambda v: np.stack([v[:, 0], v[:, 1]], 1) + 1.0,
             lambda v: np.stack([-v[:, 2], v[:, 3]], 1) - 1.0]
    y = funcs[c](x) + rng.normal(0, 0.05, size=(n, 2))
    return x, y.astype(np.float32)


def test_llirl_em_crp_recovers_synthetic_clusters(one_thread):
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    labels = [0, 1, 2, 0, 1, 2, 2, 0, 1, 0, 2, 1, 0, 1, 2]
    lib = ModelLibrary(8, 2, hidden=200, sigma=0.25, concentration=1.0, lr=1e-3, batch=32,
                       rng=np.random.default_rng(1))
    z = [lib.assign(*_synthetic_task(c, rng))[0] for c in labels]
    # the shared initial model learns only the tasks seen so far (no look-ahead): while K=1
    # it models cluster 0's tasks alone, and the fitted held-out likelihood must still open
    # cluster 1 at task 1
    assert z[:3] == [0, 1, 2]
    assert lib.num_clusters == 3
    assert adjusted_rand_index(labels, z) == pytest.approx(1.0)
    assert lib.counts == [labels.count(c) for c in range(3)]
    # test-time inference agrees with the training labels on fresh tasks of each cluster
    for c in range(3):
        x, y = _synthetic_task(c, rng)
        assert lib.infer(x, y) == z[labels.index(c)]


def _nav_windows(family, params, perm, seed, target):
    ex = explore(family, params[None], perm, 16, np.random.default_rng(seed))
    return make_windows(ex.task_rollout(0), 4, target, 4)[:2]


@pytest.mark.parametrize("nav_type,target", [(1, "reward"), (2, "next_state")])
def test_llirl_model_likelihood_higher_on_its_own_task(nav_type, target, one_thread):
    torch.manual_seed(0)
    fam = NavigationFamily(nav_type)
    seq = build_task_sequence(fam, seed=0, num_tasks=50, cluster_sizes=[12, 12, 12, 14],
                              num_unseen=0, cluster_std=0.05, min_center_distance=0.2)
    a = 0
    b = int(np.flatnonzero(seq.labels != seq.labels[a])[0])  # a task of another cluster
    xa, ya = _nav_windows(fam, seq.params[a], seq.perm, 1, target)
    xb, yb = _nav_windows(fam, seq.params[b], seq.perm, 2, target)
    xa2, ya2 = _nav_windows(fam, seq.params[a], seq.perm, 3, target)  # fresh data of task a
    model = ModelStack.init(1, xa.shape[1], ya.shape[1], 200)
    rng = np.random.default_rng(0)
    for _ in range(15):
        model.fit_epoch(torch.from_numpy(xa), torch.from_numpy(ya), np.array([1e-3]), 32, rng)
    own = model.log_likelihood(torch.from_numpy(xa2), torch.from_numpy(ya2), 0.25)[0]
    other = model.log_likelihood(torch.from_numpy(xb), torch.from_numpy(yb), 0.25)[0]
    assert own > other + 0.5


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


# ---- smoke runs through the runner ----------------------------------------------------------
SMOKES = {
    # a threshold no diff can stay above: exactly one detection once the long window is full
    "crlunsup_ewc": ["method=crlunsup_ewc", "method.long_window=4", "method.short_window=2",
                     "method.cooldown=2", "method.threshold=100"],
    "cdkd": ["method=cdkd"],
    "llirl_t1": ["method=llirl"],
    "llirl_t3": ["method=llirl", "env=navigation_type3", "tasks.num_tasks=3"],
}


@pytest.fixture(scope="module")
def smoke_runs(tmp_path_factory):
    """All smoke runs at once (they are independent): {name: run directory}."""
    base = tmp_path_factory.mktemp("smoke")
    procs = {}
    for name, args in SMOKES.items():
        out = base / name
        cmd = [sys.executable, str(ROOT / "launch" / "train.py"), "protocol=smoke",
               f"hydra.run.dir={out}", "progress=false", *args]
        procs[name] = (out, subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE,
                                             stderr=subprocess.STDOUT, text=True))
    dirs = {}
    for name, (out, p) in procs.items():
        log, _ = p.communicate(timeout=300)
        assert p.returncode == 0, f"{name} failed:\n{log[-3000:]}"
        dirs[name] = out
    return dirs


SUMMARY_KEYS = {"R_bar_ave", "R_ave", "transfer_matrix", "forgetting", "initial_performance",
                "generalization", "num_contexts", "context_assignments", "ari", "episodes",
                "assumes"}


def _load(out: Path):
    summary = json.loads((out / "summary.json").read_text())
    topics, _ = read_mcap(out / "metrics.mcap")
    assert SUMMARY_KEYS <= summary.keys()
    assert np.isfinite(summary["R_bar_ave"])
    assert topics["/summary"][0]["R_bar_ave"] == summary["R_bar_ave"]
    return summary, topics


def test_smoke_crlunsup_ewc(smoke_runs):
    s, topics = _load(smoke_runs["crlunsup_ewc"])
    assert s["assumes"] == {"task_labels": False, "num_contexts": False}
    assert s["detected_shifts"] == [4]  # the 4th update fills the long window
    assert s["num_contexts"] == 2 and s["context_assignments"] == [1, 1, 1, 1, 1, 1]
    assert s["episodes"]["context_detection"] == 0  # no exploration: rewards only
    shifts = [e for e in topics["/event"] if e["kind"] == "shift"]
    assert [e["global_iteration"] for e in shifts] == [4]
    train = topics["/train"]
    # consolidation on the batch after the detection: the penalty is on from update 5
    assert "loss_ewc" not in train[4 - 1] and "loss_ewc" in train[5 - 1]


def test_smoke_cdkd(smoke_runs):
    s, topics = _load(smoke_runs["cdkd"])
    assert s["assumes"] == {"task_labels": False, "num_contexts": True}
    assert s["cdkd"]["K"] == 4 and s["num_contexts"] == 4
    assert s["context_assignments"][:4] == [0, 1, 2, 3]  # the first K tasks seed the centres
    assert all(0 <= z < 4 for z in s["context_assignments"])
    assert any("loss_distill" in r for r in topics["/train"])


@pytest.mark.parametrize("name", ["llirl_t1", "llirl_t3"])
def test_smoke_llirl(smoke_runs, name):
    s, topics = _load(smoke_runs[name])
    assert s["assumes"] == {"task_labels": False, "num_contexts": False}
    assert s["llirl"]["target"] == {"llirl_t1": "reward", "llirl_t3": "both"}[name]
    k = s["num_contexts"]
    assert k >= 1 and len(s["context_assignments"]) == len(s["true_contexts"])
    assert all(0 <= z < k for z in s["context_assignments"])
    assert all(0 <= key < k for r in topics["/test"] for key in r["policy_keys"])
    assert len(topics["/period"][-1]["log_likelihood"]) == k
