import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.envs.mujoco import MujocoEnv
from gymnasium.utils.env_checker import check_env

import dacorl  # noqa: F401  (registers the gym envs)
from dacorl.config import compose_config
from dacorl.envs import make_family
from dacorl.envs.base import AugmentedBatch
from dacorl.envs.locomotion import ASSETS, LocomotionDynamics, LocomotionEnv, LocomotionFamily

ROOT = Path(__file__).resolve().parents[3]
ENVS = ("hopper", "halfcheetah", "ant")
RAW_DIMS = {"hopper": 11, "halfcheetah": 20, "ant": 111}
GYM_V5 = {"hopper": "Hopper-v5", "halfcheetah": "HalfCheetah-v5", "ant": "Ant-v5"}
OUR_IDS = {
    "hopper": "dacorl/HopperVel-v0",
    "halfcheetah": "dacorl/HalfCheetahVel-v0",
    "ant": "dacorl/AntVel-v0",
}


@pytest.fixture(scope="module")
def families():
    return {name: LocomotionFamily(name) for name in ENVS}


def dynamics(family, goals, seed=0) -> LocomotionDynamics:
    """The simulator with one ``MjData`` per episode (what the gymnasium env steps); the
    family's batched one is checked against it in test_locomotion_batch.py."""
    return LocomotionDynamics(
        family.name,
        family.model,
        np.asarray(goals, dtype=float).reshape(-1, 1),
        np.random.default_rng(seed),
    )


# ---- dimensions ------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ENVS)
def test_raw_and_augmented_dimensions(families, name):
    fam = families[name]
    assert fam.raw_obs_dim == RAW_DIMS[name]
    assert fam.obs_dim == RAW_DIMS[name] + 1
    assert fam.param_dim == 1 and fam.horizon == 100
    assert fam.act_dim == {"hopper": 3, "halfcheetah": 6, "ant": 8}[name]
    perm = np.random.default_rng(0).permutation(fam.obs_dim)
    env = AugmentedBatch(fam, np.full((4, 1), 0.3), perm, np.random.default_rng(0))
    obs = env.reset()
    assert obs.shape == (4, fam.obs_dim)
    obs, r, term = env.step(np.zeros((4, fam.act_dim)), np.ones(4, dtype=bool))
    assert obs.shape == (4, fam.obs_dim) and r.shape == (4,) and term.shape == (4,)
    # the target velocity sits in the permuted position of the last (parameter) column
    assert np.allclose(obs[:, np.flatnonzero(perm == fam.raw_obs_dim)[0]], 0.3)


def test_parameter_ranges(families):
    assert families["hopper"].param_high[0] == 1.0
    assert families["halfcheetah"].param_high[0] == 2.0
    assert families["ant"].param_high[0] == 0.5
    assert all(f.param_low[0] == 0.0 for f in families.values())


def test_make_family_from_env_config():
    fam = make_family(type("E", (), {"family": "locomotion", "name": "ant", "horizon": 100}))
    assert isinstance(fam, LocomotionFamily) and fam.name == "ant"


# ---- observations and rewards against the simulator's own state -----------------------------
def test_observations_are_built_from_the_simulator_state(families):
    rng = np.random.default_rng(1)
    for name in ENVS:
        fam = families[name]
        dyn = dynamics(fam, [0.2, 0.4])
        dyn.reset()
        for _ in range(5):
            obs, _, _ = dyn.step(rng.uniform(-1, 1, (2, fam.act_dim)), np.ones(2, dtype=bool))
        for b, d in enumerate(dyn.datas):
            if name == "hopper":
                want = np.concatenate([d.qpos[1:], np.clip(d.qvel, -10, 10)])
            elif name == "halfcheetah":
                want = np.concatenate([d.qpos[1:], d.qvel, d.xpos[dyn.torso]])
            else:
                want = np.concatenate([d.qpos[2:], d.qvel, np.clip(d.cfrc_ext.ravel(), -1, 1)])
            assert np.array_equal(obs[b], want), name


def test_hopper_velocity_observation_is_clipped(families):
    dyn = dynamics(families["hopper"], [0.5])
    dyn.reset()
    d = dyn.datas[0]
    d.qvel[:] = [30.0, -30.0, 0.0, 0.0, 0.0, 0.0]
    obs, _, _ = dyn.step(np.zeros((1, 3)), np.ones(1, dtype=bool))
    assert obs[0, 5] == 10.0 and obs[0, 6] == -10.0


@pytest.mark.parametrize("name", ENVS)
def test_reward_is_the_velocity_tracking_formula(families, name):
    fam = families[name]
    goals = np.array([0.0, 0.3, 0.5]) * fam.param_high[0]
    dyn = dynamics(fam, goals, seed=2)
    dyn.reset()
    dt = fam.model.opt.timestep * {"hopper": 4, "halfcheetah": 5, "ant": 5}[name]
    rng = np.random.default_rng(3)
    torso = mujoco.mj_name2id(fam.model, mujoco.mjtObj.mjOBJ_BODY, "torso")

    def x(d):  # Ant measures the torso body position, the others the root slide joint
        return d.xpos[torso, 0] if name == "ant" else d.qpos[0]

    for _ in range(10):
        before = np.array([x(d) for d in dyn.datas])
        _, r, _ = dyn.step(rng.uniform(-1, 1, (3, fam.act_dim)), np.ones(3, dtype=bool))
        after = np.array([x(d) for d in dyn.datas])
        v = (after - before) / dt
        want = {
            "hopper": 1 - 4 * np.abs(v - goals),
            "halfcheetah": -np.abs(v - goals),
            "ant": 1 - 3 * np.abs(v - goals),
        }[name]
        assert np.allclose(r, want, rtol=0, atol=1e-12)
        assert np.abs(v).max() > 0  # the bodies do move


def test_actions_are_clipped(families):
    fam = families["halfcheetah"]
    a = np.random.default_rng(0).uniform(-1, 1, (1, fam.act_dim))
    big = a * 5.0
    big[0, 0] = 7.0
    clipped = np.clip(big, -1, 1)
    runs = []
    for act in (big, clipped):
        dyn = dynamics(fam, [1.0], seed=5)
        dyn.reset()
        runs.append(dyn.step(act, np.ones(1, dtype=bool))[0])
        assert np.array_equal(dyn.datas[0].ctrl, clipped[0])
    assert np.array_equal(runs[0], runs[1])


@pytest.mark.parametrize("name", ENVS)
def test_matches_gymnasium_v5_reset_noise_dynamics_and_termination(families, name):
    """Same seed, same actions: the state gymnasium's own env reaches, step by step."""
    ours = gym.make(OUR_IDS[name], target_velocity=0.25).unwrapped
    ref = gym.make(GYM_V5[name]).unwrapped
    o_ours, _ = ours.reset(seed=7)
    o_ref, _ = ref.reset(seed=7)
    rng = np.random.default_rng(7)

    def comparable(o_ours, o_ref):
        if name == "halfcheetah":  # ours appends the torso position
            return o_ours[:17], o_ref
        if name == "ant":  # v5 drops the world body's (always zero) contact forces
            return np.concatenate([o_ours[:27], o_ours[33:]]), o_ref
        return o_ours, o_ref

    a, b = comparable(o_ours, o_ref)
    assert np.array_equal(a, b)
    for _ in range(100):
        act = rng.uniform(-1, 1, ours.action_space.shape)
        o_ours, r, term, _, _ = ours.step(act)
        o_ref, _, term_ref, _, info = ref.step(act)
        a, b = comparable(o_ours, o_ref)
        assert np.array_equal(a, b)
        assert term == term_ref
        w, c = {"hopper": (1, 4), "halfcheetah": (0, 1), "ant": (1, 3)}[name]
        assert r == pytest.approx(w - c * abs(info["x_velocity"] - 0.25), abs=1e-12)
        if term:
            break


# ---- terminations -----------------------------------------------------------------------------
def test_hopper_termination_is_the_gymnasium_healthy_check(families):
    dyn = dynamics(families["hopper"], [0.5])
    dyn.reset()
    base_q, base_v = dyn.qpos.copy(), dyn.qvel.copy()
    assert not dyn.terminated()[0]

    def term(**changes):
        dyn.qpos[:], dyn.qvel[:] = base_q, base_v
        for key, (idx, value) in changes.items():
            getattr(dyn, key)[0, idx] = value
        return bool(dyn.terminated()[0])

    assert term(qpos=(1, 0.70)) and not term(qpos=(1, 0.71))  # height must exceed 0.7
    assert term(qpos=(2, 0.2)) and term(qpos=(2, -0.2)) and not term(qpos=(2, 0.19))
    assert term(qvel=(3, 100.0)) and not term(qvel=(3, 99.0))  # state inside (-100, 100)
    assert term(qpos=(4, -100.0))
    assert not term(qpos=(0, 1e6))  # the x position is not part of the check
    assert term(qvel=(0, np.nan))


def test_ant_terminates_outside_the_height_range(families):
    dyn = dynamics(families["ant"], [0.2])
    dyn.reset()
    for z, done in (
        (0.19, True),
        (0.2, False),
        (0.75, False),
        (1.0, False),
        (1.01, True),
        (np.nan, True),
    ):
        dyn.qpos[0, 2] = z
        assert bool(dyn.terminated()[0]) == done, z


def test_ant_lifted_above_the_range_terminates_after_a_step(families):
    dyn = dynamics(families["ant"], [0.2])
    dyn.reset()
    d = dyn.datas[0]
    d.qpos[2] = 1.5
    mujoco.mj_forward(dyn.model, d)
    _, _, term = dyn.step(np.zeros((1, 8)), np.ones(1, dtype=bool))
    assert term[0]


def test_halfcheetah_never_terminates(families):
    dyn = dynamics(families["halfcheetah"], [1.0, 1.0])
    dyn.reset()
    dyn.datas[1].qpos[2] = 3.0  # upside down
    rng = np.random.default_rng(0)
    for _ in range(100):
        _, _, term = dyn.step(rng.uniform(-1, 1, (2, 6)), np.ones(2, dtype=bool))
        assert not term.any()


# ---- batching ----------------------------------------------------------------------------------
def test_inactive_episodes_are_not_simulated(families):
    fam = families["ant"]
    dyn = dynamics(fam, [0.1, 0.2, 0.3])
    dyn.reset()
    rng = np.random.default_rng(0)
    dyn.step(rng.uniform(-1, 1, (3, 8)), np.ones(3, dtype=bool))
    frozen = dyn.datas[1].qpos.copy(), dyn.datas[1].time
    moving = dyn.datas[0].time
    active = np.array([True, False, True])
    for _ in range(3):
        dyn.step(rng.uniform(-1, 1, (3, 8)), active)
    assert dyn.datas[1].time == frozen[1] and np.array_equal(dyn.datas[1].qpos, frozen[0])
    assert dyn.datas[0].time == pytest.approx(moving + 3 * dyn.dt)
    assert dyn.datas[2].time == pytest.approx(moving + 3 * dyn.dt)


def test_batched_rows_equal_single_episodes(families):
    """Each row of a batch is the episode a B = 1 simulator runs from the same start."""
    fam = families["hopper"]
    batch = dynamics(fam, [0.2, 0.8], seed=4)
    batch.reset()
    singles = []
    for b in range(2):
        s = dynamics(fam, [[0.2, 0.8][b]])
        s.reset()
        d = s.datas[0]
        d.qpos[:], d.qvel[:] = batch.datas[b].qpos, batch.datas[b].qvel
        mujoco.mj_forward(fam.model, d)
        s._read(0)
        s.x = s._forward_position()
        singles.append(s)
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = rng.uniform(-1, 1, (2, 3))
        obs, r, _ = batch.step(a, np.ones(2, dtype=bool))
        for b, s in enumerate(singles):
            o1, r1, _ = s.step(a[b : b + 1], np.ones(1, dtype=bool))
            assert np.array_equal(o1[0], obs[b]) and r1[0] == r[b]


# ---- gymnasium envs ----------------------------------------------------------------------------
@pytest.mark.parametrize("name", ENVS)
def test_gym_env_via_make(name):
    env = gym.make(OUR_IDS[name], target_velocity=0.1)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (RAW_DIMS[name],) and env.observation_space.contains(obs)
    assert env.action_space.shape == (LocomotionFamily(name).act_dim,)
    steps, truncated, terminated = 0, False, False
    while not (truncated or terminated):
        obs, r, terminated, truncated, _ = env.step(np.zeros(env.action_space.shape))
        assert isinstance(r, float)
        steps += 1
    assert steps <= 100
    if name == "halfcheetah":  # never terminates: the registration's 100-step truncation
        assert steps == 100 and truncated and not terminated
    env.close()


@pytest.mark.parametrize("name", ENVS)
def test_gym_env_follows_gymnasium_mujoco_conventions(name):
    """model, data, frame_skip, dt and the render metadata as gymnasium's v5 env of the robot."""
    env = gym.make(OUR_IDS[name], target_velocity=0.1)
    u, ref = env.unwrapped, gym.make(GYM_V5[name]).unwrapped
    assert isinstance(u, MujocoEnv)
    assert isinstance(u.model, mujoco.MjModel) and isinstance(u.data, mujoco.MjData)
    assert u.model is u.family.model and u.data is u._dyn.datas[0]  # what the dynamics steps
    assert (u.model.nq, u.model.nv, u.model.nu) == (ref.model.nq, ref.model.nv, ref.model.nu)
    assert u.frame_skip == ref.frame_skip == {"hopper": 4, "halfcheetah": 5, "ant": 5}[name]
    assert u.dt == ref.dt == u._dyn.dt == u.model.opt.timestep * u.frame_skip
    assert u.metadata == ref.metadata  # render modes and render_fps
    assert (
        u.metadata["render_fps"]
        == round(1 / u.dt)
        == {"hopper": 125, "halfcheetah": 20, "ant": 20}[name]
    )
    assert LocomotionEnv.metadata["render_modes"] == ref.metadata["render_modes"]  # make reads it
    assert u.render_mode is None
    env.reset(seed=0)
    assert u.data.time == 0
    env.step(np.zeros(env.action_space.shape))
    assert u.data.time == pytest.approx(u.dt)  # env.data is the simulation that ran
    assert np.array_equal(u.state_vector(), np.concatenate([u.data.qpos, u.data.qvel]))


@pytest.mark.parametrize("name", ENVS)
@pytest.mark.filterwarnings("ignore:.*A Box observation space m")  # unbounded, as gymnasium's
def test_gym_env_passes_gymnasium_env_checker(name):
    env = gym.make(OUR_IDS[name], target_velocity=0.1)
    # the render check makes a "human" env too, which needs a display (as for gymnasium's
    # own envs); tests/test_render.py renders the off-screen modes
    check_env(env.unwrapped, skip_render_check=True)


def test_gym_make_with_rgb_array_does_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(OUR_IDS["ant"], target_velocity=0.1, render_mode="rgb_array")
    assert env.render_mode == "rgb_array" and env.unwrapped.render_mode == "rgb_array"


def test_gym_env_set_state_then_step_measures_from_the_state_set():
    """set_state (gymnasium's) also moves the dynamics' copy of the state: the next step's
    velocity is measured from the new position, as for gymnasium's own env."""
    ours = gym.make("dacorl/HopperVel-v0", target_velocity=0.5).unwrapped
    ref = gym.make("Hopper-v5").unwrapped
    ours.reset(seed=2)
    ref.reset(seed=2)
    qpos, qvel = ours.data.qpos.copy(), ours.data.qvel.copy()
    qpos[0] += 3.0  # 3 m ahead: 375 m/s if the step measured from the old position
    qvel[1] = 0.3
    ours.set_state(qpos, qvel)
    ref.set_state(qpos, qvel)
    act = np.array([0.3, -0.2, 0.1])
    o, r, *_, info = ours.step(act)
    o_ref, *_, info_ref = ref.step(act)
    assert np.array_equal(o, o_ref) and info["x_velocity"] == pytest.approx(
        info_ref["x_velocity"], abs=1e-9
    )
    assert r == pytest.approx(1 - 4 * abs(info_ref["x_velocity"] - 0.5), abs=1e-9)


def test_gym_env_target_velocity_changes_the_reward_not_the_dynamics():
    runs = {}
    for v in (0.0, 1.5):
        env = gym.make("dacorl/HalfCheetahVel-v0", target_velocity=v)
        env.reset(seed=3)
        rng = np.random.default_rng(0)
        runs[v] = [env.step(rng.uniform(-1, 1, 6)) for _ in range(30)]
    for (o0, r0, *_, i0), (o1, r1, *_, i1) in zip(runs[0.0], runs[1.5], strict=True):
        assert np.array_equal(o0, o1) and i0["x_velocity"] == i1["x_velocity"]
        assert r0 == pytest.approx(-abs(i0["x_velocity"]), abs=1e-12)
        assert r1 == pytest.approx(-abs(i1["x_velocity"] - 1.5), abs=1e-12)


def test_gym_env_is_seeded_by_reset():
    env = gym.make("dacorl/HopperVel-v0", target_velocity=0.5)
    a, _ = env.reset(seed=11)
    b, _ = env.reset(seed=11)
    c, _ = env.reset(seed=12)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_gym_env_rejects_target_velocity_outside_the_range():
    with pytest.raises(ValueError, match="target_velocity"):
        gym.make("dacorl/AntVel-v0", target_velocity=0.6)


# ---- MuJoCo's log file ---------------------------------------------------------------------------
_WARN_SCRIPT = """
import mujoco, numpy as np
{setup}
m = mujoco.MjModel.from_xml_path({xml!r})  # HalfCheetah: the settotalmass deprecation warning
hop = mujoco.MjModel.from_xml_path({hopper!r})
d = mujoco.MjData(hop)
d.qvel[:] = 1e12  # an unstable simulation: a run-time warning
mujoco.mj_step(hop, d)
"""


def _run_in(tmp: Path, setup: str) -> subprocess.CompletedProcess:
    code = _WARN_SCRIPT.format(
        setup=setup,
        xml=os.path.join(ASSETS, "half_cheetah.xml"),
        hopper=os.path.join(ASSETS, "hopper.xml"),
    )
    tmp.mkdir()
    return subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp,
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )


def test_no_mujoco_log_file_in_the_working_directory(tmp_path):
    # Premise: plain MuJoCo writes both warnings into MUJOCO_LOG.TXT in the cwd.
    _run_in(tmp_path / "plain", "")
    log = (tmp_path / "plain" / "MUJOCO_LOG.TXT").read_text()
    assert "settotalmass" in log and "unstable" in log
    # Building any locomotion family (as the runner does) switches the file log off.
    _run_in(
        tmp_path / "dacorl",
        "from dacorl.envs.locomotion import LocomotionFamily\nLocomotionFamily('halfcheetah')",
    )
    assert list((tmp_path / "dacorl").iterdir()) == []


# ---- configs and end-to-end runs ------------------------------------------------------------
@pytest.mark.parametrize("name", ENVS)
def test_env_config_selects_ppo_and_locomotion(name):
    cfg = compose_config([f"env={name}"])
    assert cfg.env.family == "locomotion" and cfg.env.name == name and cfg.env.nav_type == 0
    assert cfg.algo.name == "ppo" and cfg.algo.lr == 1e-3 and cfg.algo.epochs == 5
    assert cfg.algo.clip == 0.2 and cfg.algo.gae_lambda == 1.0 and cfg.algo.gamma == 0.95
    assert cfg.algo.batch_episodes == 16 and cfg.algo.baseline_ridge == 1e-5
    assert 0 < cfg.tasks.min_center_distance <= 1 / 3  # 4 centres fit into [0, 1]


SMOKE = [(e, m) for e in ENVS for m in ("dacorl", "naive")]
SHORT = [
    "protocol=smoke",
    "tasks.num_tasks=3",
    "tasks.num_unseen=1",
    "protocol.iterations_per_task=2",
    "protocol.eval_every=1",
    "eval.episodes=1",
    "eval.generalization_episodes=1",
    "context.feature_episodes=4",
    "algo.batch_episodes=8",
    "progress=false",
]


@pytest.fixture(scope="module")
def smoke_runs(tmp_path_factory):
    """All six short runs launched at once (the machine has cores to spare between them)."""
    base = tmp_path_factory.mktemp("smoke")
    cwd = base / "cwd"
    cwd.mkdir()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    procs = {}
    for e, m in SMOKE:
        run_dir = base / f"{e}_{m}"
        cmd = [
            sys.executable,
            str(ROOT / "launch" / "train.py"),
            f"env={e}",
            f"method={m}",
            *SHORT,
            f"hydra.run.dir={run_dir}",
        ]
        procs[(e, m)] = (
            subprocess.Popen(
                cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
            ),
            run_dir,
        )
    out = {}
    for key, (p, run_dir) in procs.items():
        _, err = p.communicate(timeout=300)
        out[key] = (p.returncode, err, run_dir)
    return out, cwd


@pytest.mark.parametrize("name,method", SMOKE)
def test_smoke_run_end_to_end(smoke_runs, name, method):
    runs, cwd = smoke_runs
    rc, err, run_dir = runs[(name, method)]
    assert rc == 0, err[-3000:]
    s = json.loads((run_dir / "summary.json").read_text())
    assert s["env"] == name and s["method"] == method and s["algo"] == "ppo"
    assert s["iterations"] == 6 and len(s["R_ave"]) == 6
    assert np.isfinite(s["R_bar_ave"]) and np.isfinite(s["initial_performance"])
    assert s["env_steps"] > 0
    if method == "naive":
        assert s["num_contexts"] == 1
    else:
        assert 1 <= s["num_contexts"] <= 3
    assert list(cwd.iterdir()) == []  # nothing (no MUJOCO_LOG.TXT) outside the run directory
