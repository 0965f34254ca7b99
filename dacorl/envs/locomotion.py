"""MuJoCo locomotion at a target velocity, LLIRL semantics on gymnasium's models (SPEC 1.3).

``hopper``, ``halfcheetah`` and ``ant`` load the model XMLs shipped with gymnasium. One
:class:`LocomotionDynamics` serves both the batched simulator (one ``MjModel``, B ``MjData``,
observations and rewards in numpy, inactive episodes not stepped) and the single-task gymnasium
env :class:`LocomotionEnv` (B = 1), so there is one implementation of the dynamics. The
family's Hopper and HalfCheetah batches run the same class on MuJoCo's batch API instead of B
``MjData`` (:mod:`dacorl.envs.locomotion_batch`: one C call per step, bit-identical).

Semantics (the task parameter is the target velocity ``v_g``):

- actions clipped to [-1, 1]; ``mj_step(model, data, nstep=frame_skip)`` with gymnasium's
  frame_skip (4, 5, 5); ``v_x = (x_after - x_before) / dt``, ``dt = timestep * frame_skip``;
- hopper: obs ``qpos[1:]``, ``clip(qvel, -10, 10)`` (11); reward ``1 - 4 |v_x - v_g|``;
  terminates when gymnasium's healthy check fails (``qpos[2:]``, ``qvel`` inside (-100, 100),
  height ``qpos[1] > 0.7``, angle ``qpos[2]`` inside (-0.2, 0.2));
- halfcheetah: obs ``qpos[1:]``, ``qvel``, torso position xyz (20; ``data.xpos`` of the torso,
  what gym's ``get_body_com("torso")`` returns and LLIRL observes); reward ``-|v_x - v_g|``;
  never terminates;
- ant: obs ``qpos[2:]``, ``qvel``, ``clip(cfrc_ext, -1, 1)`` of all 14 bodies (13 + 14 + 84);
  ``v_x`` from the torso's ``data.xpos``; reward ``1 - 3 |v_x - v_g|``; terminates when the
  torso height ``qpos[2]`` leaves [0.2, 1.0] (or the state is not finite, as gymnasium);
  ``mj_rnePostConstraint`` after each step fills ``cfrc_ext`` (only Ant needs it).
- reset as gymnasium's v5 envs: ``mj_resetData``, ``qpos0`` plus uniform noise, ``qvel`` plus
  uniform (hopper) or Gaussian (halfcheetah, ant) noise, then ``mj_forward``. No control cost.

MuJoCo's default log handler appends every warning to ``MUJOCO_LOG.TXT`` in the working
directory (HalfCheetah's XML triggers a ``settotalmass`` deprecation warning at compile time,
an unstable simulation one at run time). Loading a model here switches MuJoCo's file log off
for the process (console printing stays on), so a run writes nothing outside its directory.

The gymnasium envs follow gymnasium's MuJoCo conventions (:class:`LocomotionEnv` is a
``gymnasium.envs.mujoco.MujocoEnv``): ``model``, ``data``, ``frame_skip``, ``dt``, ``set_state``,
``render_mode`` in ``metadata["render_modes"]``, ``metadata["render_fps"] = round(1 / dt)`` and
gymnasium's renderer with its v5 cameras. Off-screen rendering needs an OpenGL backend chosen by
``MUJOCO_GL``; on a machine without a display and without ``MUJOCO_GL`` set, ``egl`` is chosen
(docs/mujoco.md). :func:`record_episode` returns the frames of one episode (a video's frames).
No training path renders or imports the renderer.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import gymnasium as gym
import mujoco
import numpy as np

from dacorl.envs.base import BatchDynamics, TaskFamily

ASSETS = os.path.join(os.path.dirname(gym.__file__), "envs", "mujoco", "assets")


@dataclass(frozen=True)
class LocomotionSpec:
    xml: str
    frame_skip: int
    v_max: float  # v_g in [0, v_max]
    reset_noise: float
    gaussian_qvel_noise: bool  # gymnasium: uniform for Hopper, Gaussian for HalfCheetah/Ant
    raw_obs_dim: int
    alive_bonus: float
    velocity_weight: float


SPECS = {
    "hopper": LocomotionSpec("hopper.xml", 4, 1.0, 5e-3, False, 11, 1.0, 4.0),
    "halfcheetah": LocomotionSpec("half_cheetah.xml", 5, 2.0, 0.1, True, 20, 0.0, 1.0),
    "ant": LocomotionSpec("ant.xml", 5, 0.5, 0.1, True, 111, 1.0, 3.0),
}

HOPPER_HEALTHY_STATE = 100.0
HOPPER_MIN_Z = 0.7
HOPPER_MAX_ANGLE = 0.2
ANT_Z_RANGE = (0.2, 1.0)


def disable_mujoco_file_log() -> None:
    """Stop MuJoCo's default handler from writing MUJOCO_LOG.TXT into the working directory."""
    cfg = mujoco.MjLogConfig.get()
    if cfg.logto_file:
        cfg.logto_file = False
        cfg.set()


@contextmanager
def quiet_mujoco() -> Iterator[None]:
    """Silence MuJoCo's console messages for the block (e.g. compiling gymnasium's models)."""
    disable_mujoco_file_log()
    cfg = mujoco.MjLogConfig.get()
    console = cfg.logto_console
    cfg.logto_console = False
    cfg.set()
    try:
        yield
    finally:
        cfg.logto_console = console
        cfg.set()


def load_model(name: str) -> mujoco.MjModel:
    """gymnasium's model of ``name``, compiled without writing or printing its known warnings."""
    # half_cheetah.xml's settotalmass is deprecated in MuJoCo 4: a fixed, harmless message
    # that would otherwise be printed by every process that builds the family.
    with quiet_mujoco():
        return mujoco.MjModel.from_xml_path(os.path.join(ASSETS, SPECS[name].xml))


def reset_draws(
    m: mujoco.MjModel, spec, size: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """The initial (qpos, qvel) of ``size`` episodes, gymnasium's v5 reset noise: every
    simulator draws them here, so the same generator gives the same states in each."""
    noise = spec.reset_noise
    qpos = m.qpos0 + rng.uniform(-noise, noise, size=(size, m.nq))
    if spec.gaussian_qvel_noise:
        qvel = noise * rng.standard_normal((size, m.nv))
    else:
        qvel = rng.uniform(-noise, noise, size=(size, m.nv))
    return qpos, qvel


class LocomotionDynamics(BatchDynamics):
    """B episodes of one model, each with its own target velocity ``params[b, 0]``.

    ``rng`` draws the reset noise; it is an attribute so the gymnasium env can reseed it.
    """

    def __init__(
        self, name: str, model: mujoco.MjModel, params: np.ndarray, rng: np.random.Generator
    ):
        self._init_common(name, model, params, rng)
        b = self.size
        self.datas = [mujoco.MjData(model) for _ in range(b)]
        # Cached views into each MjData (they stay valid as long as the MjData lives); fetching
        # them anew per step costs more than the copies themselves.
        self._ctrl = [d.ctrl for d in self.datas]
        self._qpos_v = [d.qpos for d in self.datas]
        self._qvel_v = [d.qvel for d in self.datas]
        self._xpos_v = [d.xpos[self.torso] for d in self.datas]
        self._cfrc_v = [d.cfrc_ext.reshape(-1) for d in self.datas]
        self.qpos = np.zeros((b, model.nq))
        self.qvel = np.zeros((b, model.nv))
        self.torso_xpos = np.zeros((b, 3))
        self.cfrc = np.zeros((b, model.nbody * 6))

    def _init_common(
        self, name: str, model: mujoco.MjModel, params: np.ndarray, rng: np.random.Generator
    ) -> None:
        self.name = name
        self.spec = SPECS[name]
        self.model = model
        self.rng = rng
        self.v_goal = np.asarray(params, dtype=np.float64).reshape(len(params), -1)[:, 0].copy()
        b = self.size = len(self.v_goal)
        self.dt = model.opt.timestep * self.spec.frame_skip
        self.torso = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "torso")
        self.x = np.zeros(b)  # the forward position v_x is measured on
        self.v_x = np.zeros(b)  # forward velocity of the last step
        self._ant = name == "ant"
        self._cheetah = name == "halfcheetah"

    # ---- state -> observation, reward, termination (vectorised over rows) ------------------
    def _forward_position(self) -> np.ndarray:
        return self.torso_xpos[:, 0].copy() if self._ant else self.qpos[:, 0].copy()

    def observe(self) -> np.ndarray:
        if self.name == "hopper":
            return np.concatenate([self.qpos[:, 1:], np.clip(self.qvel, -10.0, 10.0)], axis=1)
        if self._cheetah:
            return np.concatenate([self.qpos[:, 1:], self.qvel, self.torso_xpos], axis=1)
        return np.concatenate([self.qpos[:, 2:], self.qvel, np.clip(self.cfrc, -1.0, 1.0)], axis=1)

    def reward(self, v_x: np.ndarray) -> np.ndarray:
        s = self.spec
        return s.alive_bonus - s.velocity_weight * np.abs(v_x - self.v_goal)

    def terminated(self) -> np.ndarray:
        if self.name == "hopper":
            state = np.concatenate([self.qpos[:, 2:], self.qvel], axis=1)
            healthy = (
                (np.abs(state) < HOPPER_HEALTHY_STATE).all(axis=1)
                & (self.qpos[:, 1] > HOPPER_MIN_Z)
                & (np.abs(self.qpos[:, 2]) < HOPPER_MAX_ANGLE)
            )
            return ~healthy
        if self._ant:
            z = self.qpos[:, 2]
            lo, hi = ANT_Z_RANGE
            finite = np.isfinite(self.qpos).all(axis=1) & np.isfinite(self.qvel).all(axis=1)
            return ~(finite & (z >= lo) & (z <= hi))
        return np.zeros(self.size, dtype=bool)

    def _read(self, b: int) -> None:
        self.qpos[b] = self._qpos_v[b]
        self.qvel[b] = self._qvel_v[b]
        if self._ant:
            self.torso_xpos[b] = self._xpos_v[b]
            self.cfrc[b] = self._cfrc_v[b]
        elif self._cheetah:
            self.torso_xpos[b] = self._xpos_v[b]

    # ---- BatchDynamics -------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        m = self.model
        qpos, qvel = reset_draws(m, self.spec, self.size, self.rng)
        for i, d in enumerate(self.datas):
            mujoco.mj_resetData(m, d)
            d.qpos[:] = qpos[i]
            d.qvel[:] = qvel[i]
            mujoco.mj_forward(m, d)  # positions (xpos) consistent with the new state
            self._read(i)
        self.x = self._forward_position()
        return self.observe()

    def step(
        self, actions: np.ndarray, active: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        m, fs = self.model, self.spec.frame_skip
        a = np.clip(actions, -1.0, 1.0)
        for i in np.flatnonzero(active):  # finished episodes are not simulated
            d = self.datas[i]
            self._ctrl[i][:] = a[i]
            mujoco.mj_step(m, d, nstep=fs)
            if self._ant:
                mujoco.mj_rnePostConstraint(m, d)  # cfrc_ext is not computed by mj_step
            self._read(i)
        x_after = self._forward_position()
        self.v_x = (x_after - self.x) / self.dt
        self.x = x_after
        return self.observe(), self.reward(self.v_x), self.terminated()


class LocomotionFamily(TaskFamily):
    def __init__(self, name: str, horizon: int = 100):
        if name not in SPECS:
            raise ValueError(f"locomotion env must be one of: {', '.join(SPECS)} (got {name!r})")
        spec = SPECS[name]
        self.spec = spec
        self.name = name
        self.model = load_model(name)
        self.raw_obs_dim = spec.raw_obs_dim
        self.act_dim = int(self.model.nu)
        self.param_dim = 1
        self.horizon = horizon
        self.param_low = np.zeros(1)
        self.param_high = np.array([spec.v_max])
        self.action_low = -np.ones(self.act_dim)
        self.action_high = np.ones(self.act_dim)

    def make_dynamics(self, params: np.ndarray, rng: np.random.Generator) -> LocomotionDynamics:
        """Hopper and HalfCheetah on MuJoCo's batch API (bit-identical, one C call per step:
        :mod:`dacorl.envs.locomotion_batch`), Ant on one ``MjData`` per episode."""
        from dacorl.envs.locomotion_batch import BATCHED, BatchLocomotionDynamics

        if self.name in BATCHED:
            return BatchLocomotionDynamics(self.name, self.model, params, rng)
        return LocomotionDynamics(self.name, self.model, params, rng)


def __getattr__(name: str):
    # the gymnasium env and the renderer live in dacorl.envs.locomotion_gym, imported only
    # when asked for: no training path loads them
    if name in (
        "LocomotionEnv",
        "choose_headless_gl",
        "record_episode",
        "DEFAULT_CAMERAS",
        "RENDER_MODES",
    ):
        from dacorl.envs import locomotion_gym

        return getattr(locomotion_gym, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
