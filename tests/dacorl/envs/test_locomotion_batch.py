"""The family's batched Hopper and HalfCheetah (mujoco.batch) against one MjData per episode:
bit-identical observations, rewards, terminations and reset draws, step for step."""

import numpy as np
import pytest

from dacorl.envs.base import AugmentedBatch
from dacorl.envs.locomotion import LocomotionDynamics, LocomotionFamily
from dacorl.envs.locomotion_batch import BatchLocomotionDynamics
from dacorl.rollout import collect


@pytest.fixture(scope="module", params=["hopper", "halfcheetah"])
def family(request):
    return LocomotionFamily(request.param)


def _pair(family, n, seed):
    goals = np.linspace(0, family.param_high[0], n)[:, None]
    loop = LocomotionDynamics(family.name, family.model, goals, np.random.default_rng(seed))
    batch = family.make_dynamics(goals, np.random.default_rng(seed))
    return loop, batch


def test_the_family_batches_hopper_and_halfcheetah_but_not_ant(family):
    assert isinstance(
        family.make_dynamics(np.zeros((2, 1)), np.random.default_rng(0)), BatchLocomotionDynamics
    )
    ant = LocomotionFamily("ant").make_dynamics(np.zeros((2, 1)), np.random.default_rng(0))
    assert type(ant) is LocomotionDynamics
    with pytest.raises(ValueError):
        BatchLocomotionDynamics("ant", ant.model, np.zeros((1, 1)), np.random.default_rng(0))


def test_bit_identical_to_one_mjdata_per_episode(family):
    """Whole arrays, ended episodes included, over resets that reuse the simulator; actions
    outside [-1, 1]; episodes ending at different steps (Hopper)."""
    loop, batch = _pair(family, 9, seed=3)
    rng = np.random.default_rng(5)
    for _ in range(3):
        assert np.array_equal(loop.reset(), batch.reset())
        assert np.array_equal(loop.x, batch.x)
        active = np.ones(9, dtype=bool)
        for _ in range(100):
            a = 1.5 * rng.standard_normal((9, family.act_dim))
            for x, y in zip(loop.step(a, active), batch.step(a, active), strict=True):
                assert np.array_equal(x, y)
            assert np.array_equal(loop.qpos, batch.qpos) and np.array_equal(loop.v_x, batch.v_x)
            active &= ~loop.terminated()
            if not active.any():
                break
    # the reset noise came from the generators in the same order: both are in the same state
    assert loop.rng.bit_generator.state == batch.rng.bit_generator.state


def test_ended_episodes_are_not_stepped(family):
    _, batch = _pair(family, 3, seed=0)
    batch.reset()
    rng = np.random.default_rng(0)
    batch.step(rng.uniform(-1, 1, (3, family.act_dim)), np.ones(3, dtype=bool))
    time = batch.batch.bind("time")
    frozen, t0 = batch.qpos[1].copy(), time.copy()
    for _ in range(3):
        batch.step(rng.uniform(-1, 1, (3, family.act_dim)), np.array([True, False, True]))
    assert np.array_equal(batch.qpos[1], frozen) and time[1] == t0[1]
    assert time[0] == pytest.approx(t0[0] + 3 * batch.dt)


def test_rollouts_are_identical_through_the_augmented_batch(family):
    """What training and tests see: ``collect`` on the batched and on the per-MjData simulator
    with the same generator gives the same rollout."""
    perm = np.random.default_rng(1).permutation(family.obs_dim)
    outs = []
    for batched in (False, True):
        rng = np.random.default_rng(2)
        env = AugmentedBatch(family, np.full((6, 1), 0.5), perm, rng)
        if not batched:
            env.dynamics = LocomotionDynamics(family.name, family.model, env.params, rng)
        outs.append(
            collect(env, lambda o, r=rng: r.normal(size=(len(o), family.act_dim)), family.horizon)
        )
    for f in ("obs", "actions", "rewards", "mask", "last_obs"):
        assert np.array_equal(getattr(outs[0], f), getattr(outs[1], f)), f
