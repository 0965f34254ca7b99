"""Off-screen rendering of the gymnasium locomotion envs and record_episode (docs/mujoco.md).

Headless: MUJOCO_GL=egl (Mesa's llvmpipe through EGL, no GPU, no X server), chosen by the env
when MUJOCO_GL is unset and there is no display. Frames are small to keep the software
rasteriser cheap.
"""

import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import dacorl  # noqa: F401  (registers the gym envs)
from dacorl.envs.locomotion import LocomotionEnv, choose_headless_gl, record_episode

ENVS = ("hopper", "halfcheetah", "ant")
OUR_IDS = {
    "hopper": "dacorl/HopperVel-v0",
    "halfcheetah": "dacorl/HalfCheetahVel-v0",
    "ant": "dacorl/AntVel-v0",
}
GYM_V5 = {"hopper": "Hopper-v5", "halfcheetah": "HalfCheetah-v5", "ant": "Ant-v5"}
W, H = 160, 120  # not square: a transposed frame would not pass


def other_pose(model, qpos):
    """The same root position, every other joint at 80 % of its range."""
    q = qpos.copy()
    for j in range(model.njnt):
        if model.joint(j).name.startswith("root"):
            continue
        lo, hi = model.jnt_range[j]
        q[model.jnt_qposadr[j]] = lo + 0.8 * (hi - lo)
    return q


def robot_fraction(frame):
    """Share of pixels in the robots' orange-brown (material rgba .8 .6 .4): the floor is
    white-green and black, the sky blue-grey, so only the robot has red well above blue."""
    f = frame.astype(int)
    return float(((f[..., 0] - f[..., 2]) > 60).mean())


def changed_fraction(a, b):
    return float((np.abs(a.astype(int) - b.astype(int)).sum(axis=-1) > 30).mean())


def gym_frame(env):
    """gymnasium's own renderer does not make its context current before rendering."""
    viewer = env.mujoco_renderer._viewers.get(env.render_mode)
    if viewer is not None:
        viewer.make_context_current()
    return env.render()


def assert_not_blank(frame):
    assert frame.dtype == np.uint8 and frame.shape == (H, W, 3)
    assert frame.std() > 20  # a failed or empty context reads back one colour (std 0)
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 50
    assert robot_fraction(frame) > 0.003  # the robot is in the picture, not only the floor


@pytest.mark.parametrize("name", ENVS)
def test_rgb_frame_is_not_blank_and_follows_the_state(name):
    env = gym.make(OUR_IDS[name], target_velocity=0.1, render_mode="rgb_array", width=W, height=H)
    u = env.unwrapped
    env.reset(seed=0)
    a = env.render()
    assert_not_blank(a)
    assert np.array_equal(env.render(), a)  # same state, same frame
    u.set_state(other_pose(u.model, u.data.qpos), u.data.qvel.copy())
    b = env.render()
    assert_not_blank(b)
    assert changed_fraction(a, b) > 0.01  # the legs moved (2-7 % of the pixels here)
    for _ in range(5):
        env.step(np.ones(env.action_space.shape))
    assert changed_fraction(b, env.render()) > 0.005
    env.close()


@pytest.mark.parametrize("name", ENVS)
def test_frames_are_gymnasium_v5_frames(name):
    """The same state, camera and size render to the same pixels as gymnasium's own env."""
    ours = gym.make(
        OUR_IDS[name], target_velocity=0.1, render_mode="rgb_array", width=W, height=H
    ).unwrapped
    ref = gym.make(GYM_V5[name], render_mode="rgb_array", width=W, height=H).unwrapped
    ours.reset(seed=3)
    ref.reset(seed=3)
    assert np.array_equal(ours.render(), gym_frame(ref))
    rng = np.random.default_rng(0)
    for _ in range(3):
        act = rng.uniform(-1, 1, ours.action_space.shape)
        ours.step(act)
        ref.step(act)
    assert np.array_equal(ours.render(), gym_frame(ref))
    ours.close()
    ref.close()


def test_envs_render_in_their_own_context():
    """Two envs (models, sizes) rendering in turn: each frame is the one it renders alone
    (gymnasium's renderer draws into whichever context was made current last)."""
    hop = gym.make(
        OUR_IDS["hopper"], target_velocity=0.1, render_mode="rgb_array", width=W, height=H
    )
    hop.reset(seed=0)
    alone = hop.render()
    ant = gym.make(
        OUR_IDS["ant"], target_velocity=0.1, render_mode="rgb_array", width=96, height=64
    )
    ant.reset(seed=0)
    ant_alone = ant.render()
    assert ant_alone.shape == (64, 96, 3)
    assert np.array_equal(hop.render(), alone)
    assert np.array_equal(ant.render(), ant_alone)
    hop.close()
    ant.close()


def test_depth_and_rgbd_modes():
    env = gym.make(
        OUR_IDS["hopper"], target_velocity=0.1, render_mode="rgbd_tuple", width=W, height=H
    )
    env.reset(seed=0)
    rgb, depth = env.render()
    assert_not_blank(rgb)
    assert depth.shape == (H, W) and depth.dtype == np.float32
    # the z-buffer in [0, 1] (non-linear in distance): the floor recedes, the robot is nearer
    assert ((depth >= 0) & (depth <= 1)).all() and depth.max() - depth.min() > 0.01
    env.close()


def test_render_without_a_render_mode_warns_and_returns_none():
    env = LocomotionEnv("hopper", 0.1)
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


def test_unknown_render_mode_is_refused():
    with pytest.raises(ValueError, match="render_mode"):
        LocomotionEnv("hopper", 0.1, render_mode="rgb")


# ---- the GL backend ----------------------------------------------------------------------
def test_headless_default_backend_is_egl():
    """Without MUJOCO_GL and without a display the env picks EGL and renders (gymnasium
    alone would pick GLFW, whose window-less context fails in MjrContext)."""
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY")
    }
    code = (
        "import os, gymnasium as gym, dacorl\n"
        "e = gym.make('dacorl/HopperVel-v0', target_velocity=0.5, render_mode='rgb_array',"
        " width=64, height=48)\n"
        "e.reset(seed=0)\n"
        "f = e.render()\n"
        "print(os.environ['MUJOCO_GL'], e.unwrapped.mujoco_renderer.viewer.backend,"
        " f.shape, f.std() > 20)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    ).stdout.split("\n")[-2]
    assert out == "egl egl (48, 64, 3) True"


def test_an_explicit_backend_or_a_display_is_left_alone(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    assert choose_headless_gl() == "osmesa"
    monkeypatch.delenv("MUJOCO_GL")
    monkeypatch.setenv("DISPLAY", ":0")
    assert choose_headless_gl() is None and "MUJOCO_GL" not in os.environ


# ---- record_episode ---------------------------------------------------------------------------
def test_record_episode_frames_and_size():
    zero = np.zeros(6)
    frames = record_episode(
        "halfcheetah", [1.5], lambda obs: zero, width=80, height=60, seed=4, horizon=12
    )
    assert frames.dtype == np.uint8 and frames.shape == (13, 60, 80, 3)  # reset + 12 steps
    # frame 0 is the reset state through the tracking camera
    env = LocomotionEnv(
        "halfcheetah", 1.5, render_mode="rgb_array", width=80, height=60, camera_name="track"
    )
    env.reset(seed=4)
    assert np.array_equal(frames[0], env.render())
    for t in range(1, 13):
        env.step(zero)
        assert np.array_equal(frames[t], env.render())
    env.close()
    assert changed_fraction(frames[0], frames[-1]) > 0.005
    for f in frames:  # the tracking camera keeps the robot in the picture
        assert f.std() > 20 and robot_fraction(f) > 0.003
    again = record_episode(
        "halfcheetah", 1.5, lambda obs: zero, width=80, height=60, seed=4, horizon=12
    )
    assert np.array_equal(frames, again)


def test_record_episode_stops_at_termination_and_feeds_the_policy():
    # the episode a plain env runs with the same seed and actions: hopper falls over
    act = np.array([1.0, -1.0, 1.0])
    env = LocomotionEnv("hopper", 0.5)
    obs, _ = env.reset(seed=1)
    seen_want, steps, terminated = [obs], 0, False
    while not terminated and steps < 100:
        obs, _, terminated, _, _ = env.step(act)
        seen_want.append(obs)
        steps += 1
    assert terminated and steps < 100  # premise: it does terminate within the horizon
    perm = np.arange(12)[::-1]  # the augmented observation, shuffled as a run's perm does
    seen = []

    def policy(x):
        seen.append(x)
        return act

    frames = record_episode("hopper", 0.5, policy, width=48, height=32, seed=1, obs_perm=perm)
    assert frames.shape == (steps + 1, 32, 48, 3)
    assert len(seen) == steps
    for x, raw in zip(seen, seen_want, strict=False):
        assert np.array_equal(x, np.concatenate([raw, [0.5]])[perm])


def test_record_episode_rejects_an_unknown_family():
    with pytest.raises(ValueError, match="locomotion env"):
        record_episode("walker", 0.5, lambda obs: obs)
