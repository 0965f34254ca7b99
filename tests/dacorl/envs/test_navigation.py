import gymnasium as gym
import numpy as np
import pytest

import dacorl  # noqa: F401  (registers the gym envs)
from dacorl.envs.base import AugmentedBatch
from dacorl.envs.navigation import NavigationFamily, navigation_step, split_params


def test_reward_is_distance_after_step_plus_control_cost():
    pos = np.array([[0.0, 0.0]])
    goal = np.array([[0.3, 0.4]])
    new, r, done = navigation_step(pos, np.array([[0.05, -0.02]]), goal, None, 0.0)
    assert np.allclose(new, [[0.05, -0.02]])
    expected = -np.hypot(0.3 - 0.05, 0.4 + 0.02) - 0.01 * (0.05**2 + 0.02**2)
    assert r[0] == pytest.approx(expected)
    assert not done[0]


def test_actions_are_clipped_per_axis():
    new, r, _ = navigation_step(
        np.zeros((1, 2)), np.array([[3.0, -0.5]]), np.ones((1, 2)), None, 0.0
    )
    assert np.allclose(new, [[0.1, -0.1]])
    assert r[0] == pytest.approx(-np.hypot(0.9, 1.1) - 0.01 * 0.02)


def test_success_is_a_per_axis_box_not_a_disc():
    goal = np.array([[0.0, 0.0]])
    # 0.009 on both axes: Euclidean distance 0.0127 > 0.01 but inside the per-axis box
    _, _, done = navigation_step(np.array([[0.009, 0.009]]), np.zeros((1, 2)), goal, None, 0.0)
    assert done[0]
    _, _, done = navigation_step(np.array([[0.011, 0.0]]), np.zeros((1, 2)), goal, None, 0.0)
    assert not done[0]


def test_puddle_blocks_the_step_and_type3_penalises_it():
    # Type III params: three puddle centres then the goal
    params = np.array([[0.15, 0.0, 0.9, 0.9, -0.9, -0.9, 0.5, 0.5]])
    goals, centres = split_params(3, params)
    pos = np.array([[0.0, 0.0]])
    # candidate (0.1, 0): distance 0.05 to the radius-0.1 puddle centre -> blocked
    new, r, _ = navigation_step(pos, np.array([[0.1, 0.0]]), goals, centres, -0.1)
    assert np.allclose(new, pos)
    assert r[0] == pytest.approx(-np.hypot(0.5, 0.5) - 0.01 * 0.01 - 0.1)
    # same in Type II semantics (penalty 0): blocked, no penalty
    new, r2, _ = navigation_step(pos, np.array([[0.1, 0.0]]), goals, centres, 0.0)
    assert np.allclose(new, pos)
    assert r2[0] == pytest.approx(r[0] + 0.1)
    # a step away from the puddle is not blocked
    new, _, _ = navigation_step(pos, np.array([[0.0, 0.1]]), goals, centres, -0.1)
    assert np.allclose(new, [[0.0, 0.1]])


def test_puddle_boundary_counts_as_inside():
    centres = np.array([[[0.2, 0.0], [5, 5], [-5, -5]]])
    new, _, _ = navigation_step(
        np.array([[0.0, 0.0]]), np.array([[0.1, 0.0]]), np.ones((1, 2)), centres, 0.0
    )
    assert np.allclose(new, [[0.0, 0.0]])  # distance exactly 0.1 == radius


@pytest.mark.parametrize(
    "nav_type,start,param_dim", [(1, (0, 0), 2), (2, (-0.5, -0.5), 6), (3, (0, 0), 8)]
)
def test_types(nav_type, start, param_dim):
    fam = NavigationFamily(nav_type)
    assert fam.param_dim == param_dim and fam.obs_dim == 2 + param_dim
    assert np.allclose(fam.start, start)
    if nav_type == 2:
        goals, _ = split_params(2, np.zeros((1, 6)) + 0.9)
        assert np.allclose(goals, [[0.5, 0.5]])


def test_tasks_with_puddles_on_the_start_are_invalid():
    fam = NavigationFamily(2)
    assert not fam.is_valid(np.array([-0.45, -0.5, 0.4, 0.4, 0.0, 0.0]))
    assert fam.is_valid(np.array([0.0, 0.4, 0.4, 0.0, 0.3, 0.3]))


def test_gym_env_matches_batched_dynamics_and_truncates_at_100():
    task = [0.2, 0.3, 0.4, -0.3, -0.2, 0.3, 0.4, 0.4]
    env = gym.make("dacorl/Navigation-v0", nav_type=3, task=task)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (2,) and np.allclose(obs, [0, 0])
    fam = NavigationFamily(3)
    batch = AugmentedBatch(fam, np.array([task]), np.arange(fam.obs_dim), None)
    bobs = batch.reset()
    rng = np.random.default_rng(0)
    steps = 0
    while True:
        a = rng.uniform(-0.2, 0.2, size=2)
        obs, r, term, trunc, _ = env.step(a)
        bobs, br, bterm = batch.step(a[None], np.ones(1, dtype=bool))
        steps += 1
        assert np.allclose(obs, bobs[0, :2]) and r == pytest.approx(br[0])
        assert np.allclose(bobs[0, 2:], task)  # identity permutation: params appended
        if term or trunc:
            break
    assert steps == 100 and trunc


def test_gym_env_rejects_wrong_task_size():
    with pytest.raises(ValueError, match="needs 2 values"):
        gym.make("dacorl/Navigation-v0", nav_type=1, task=[0.1, 0.2, 0.3])
