"""The single-task gymnasium envs ``dacorl/HopperVel-v0``, ``HalfCheetahVel-v0``, ``AntVel-v0``
(``gymnasium.make(id, target_velocity=v)``) and off-screen rendering (docs/mujoco.md).

They follow gymnasium's MuJoCo conventions and share :class:`~dacorl.envs.locomotion.
LocomotionDynamics` (B = 1) with the batched training simulator: one implementation of the
dynamics. Kept apart from :mod:`dacorl.envs.locomotion` so no training path imports the
renderer.
"""

from __future__ import annotations

import os
from collections.abc import Callable

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium.envs.mujoco import MujocoEnv
from gymnasium.envs.mujoco.ant_v5 import DEFAULT_CAMERA_CONFIG as ANT_CAMERA
from gymnasium.envs.mujoco.half_cheetah_v5 import DEFAULT_CAMERA_CONFIG as HALFCHEETAH_CAMERA
from gymnasium.envs.mujoco.hopper_v5 import DEFAULT_CAMERA_CONFIG as HOPPER_CAMERA
from gymnasium.envs.mujoco.mujoco_env import DEFAULT_SIZE

from dacorl.envs.locomotion import ASSETS, LocomotionDynamics, LocomotionFamily

#: gymnasium's v5 default cameras (a free camera; ``camera_name="track"`` follows the body)
DEFAULT_CAMERAS = {"hopper": HOPPER_CAMERA, "halfcheetah": HALFCHEETAH_CAMERA, "ant": ANT_CAMERA}
#: the render modes of gymnasium's MuJoCo envs; all but "human" render off-screen
RENDER_MODES = ["human", "rgb_array", "depth_array", "rgbd_tuple"]


def choose_headless_gl() -> str | None:
    """``MUJOCO_GL`` as set, else ``"egl"`` on a machine without a display (set in os.environ).

    gymnasium's renderer otherwise tries GLFW first, whose context "succeeds" without a display
    and then fails in ``MjrContext``. EGL with Mesa's software rasteriser needs no GPU and no
    X server; ``MUJOCO_GL=osmesa`` is the alternative (docs/mujoco.md). Set before the first
    OpenGL context (and before PyOpenGL is imported) of the process.
    """
    if "MUJOCO_GL" not in os.environ and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        os.environ["MUJOCO_GL"] = "egl"
    return os.environ.get("MUJOCO_GL")


class LocomotionEnv(MujocoEnv):
    """Single-task locomotion for users: raw observations, reward and termination as above.

    ``gymnasium.make("dacorl/HopperVel-v0", target_velocity=0.5)`` (also ``HalfCheetahVel``,
    ``AntVel``); the registration adds the 100-step truncation.

    A ``gymnasium.envs.mujoco.MujocoEnv``: ``model`` (the family's ``MjModel``), ``data`` (the
    ``MjData`` the dynamics steps), ``frame_skip``, ``dt``, ``set_state``, ``state_vector`` and
    ``get_body_com``; ``render_mode``, ``width``, ``height``, ``camera_id``, ``camera_name``,
    ``default_camera_config`` (gymnasium's v5 camera of the same robot by default),
    ``max_geom`` and ``visual_options`` as gymnasium's envs take them. The simulation is
    :class:`LocomotionDynamics` (B = 1), the one the batched family runs.
    """

    metadata = {"render_modes": RENDER_MODES}  # an instance adds render_fps = round(1 / dt)

    def __init__(
        self,
        env_name: str = "hopper",
        target_velocity: float = 0.0,
        render_mode: str | None = None,
        width: int = DEFAULT_SIZE,
        height: int = DEFAULT_SIZE,
        camera_id: int | None = None,
        camera_name: str | None = None,
        default_camera_config: dict | None = None,
        max_geom: int = 1000,
        visual_options: dict[int, bool] | None = None,
    ):
        self.family = LocomotionFamily(env_name)
        v_max = self.family.spec.v_max
        if not 0.0 <= target_velocity <= v_max:
            raise ValueError(
                f"target_velocity for {env_name} must be in [0, {v_max}] (got {target_velocity})"
            )
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(
                f"render_mode must be one of: {', '.join(RENDER_MODES)} (got {render_mode!r})"
            )
        if render_mode is not None and render_mode != "human":
            choose_headless_gl()
        self.target_velocity = float(target_velocity)
        self._dyn = LocomotionDynamics(
            env_name, self.family.model, np.array([[self.target_velocity]]), np.random.default_rng()
        )
        d = self.family.raw_obs_dim
        if default_camera_config is None:
            default_camera_config = DEFAULT_CAMERAS[env_name]
        # MujocoEnv's set-up (model and data from _initialize_simulation, frame_skip, renderer)
        MujocoEnv.__init__(
            self,
            os.path.join(ASSETS, self.family.spec.xml),
            self.family.spec.frame_skip,
            gym.spaces.Box(-np.inf, np.inf, (d,), np.float64),
            render_mode=render_mode,
            width=width,
            height=height,
            camera_id=camera_id,
            camera_name=camera_name,
            default_camera_config=default_camera_config,
            max_geom=max_geom,
            visual_options=visual_options,
        )
        self.metadata = {
            "render_modes": list(RENDER_MODES),
            "render_fps": int(np.round(1.0 / self.dt)),
        }
        self.action_space = gym.spaces.Box(-1.0, 1.0, (self.family.act_dim,), np.float32)
        self._active = np.ones(1, dtype=bool)

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """The family's model and the dynamics' MjData (MujocoEnv would load its own)."""
        model = self.family.model
        # as MujocoEnv: grow the offscreen framebuffer to the render size (never shrink it)
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, self._dyn.datas[0]

    def _sync(self) -> None:
        """Re-read the simulator state into the dynamics after it was set from outside."""
        self._dyn._read(0)
        self._dyn.x = self._dyn._forward_position()

    def set_state(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        super().set_state(qpos, qvel)
        self._sync()  # the next step's velocity is measured from the state set here

    def do_simulation(self, ctrl: np.ndarray, n_frames: int) -> None:
        super().do_simulation(ctrl, n_frames)
        self._sync()

    def reset_model(self) -> np.ndarray:
        # MujocoEnv.reset: Env.reset(seed), mj_resetData, this, then a frame in "human" mode
        self._dyn.rng = self.np_random  # gymnasium's seeding drives the reset noise
        return self._dyn.reset()[0]

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        obs, reward, terminated = self._dyn.step(
            np.asarray(action, dtype=np.float64).reshape(1, -1), self._active
        )
        info = {"x_velocity": float(self._dyn.v_x[0])}
        if self.render_mode == "human":
            self.render()
        return obs[0], float(reward[0]), bool(terminated[0]), False, info

    def render(self):
        """A frame in ``render_mode`` (``rgb_array``: uint8 H x W x 3); None without one."""
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode: pass render_mode= to "
                "gymnasium.make (e.g. 'rgb_array')"
            )
            return None
        viewer = self.mujoco_renderer._viewers.get(self.render_mode)
        if viewer is not None:  # several envs in one process: render in this env's context
            viewer.make_context_current()
        return self.mujoco_renderer.render(self.render_mode)


def record_episode(
    family: str,
    params: float | np.ndarray,
    policy: Callable[[np.ndarray], np.ndarray],
    *,
    width: int = DEFAULT_SIZE,
    height: int = DEFAULT_SIZE,
    seed: int | None = None,
    horizon: int = 100,
    camera_name: str | None = "track",
    obs_perm: np.ndarray | None = None,
) -> np.ndarray:
    """The frames of one episode of task ``params`` of ``family``: uint8 (T, height, width, 3).

    ``policy(obs) -> action`` sees the raw observation, or with ``obs_perm`` the augmented one
    the platform's policies see, ``concat(obs, params)[obs_perm]`` (AugmentedBatch). Frame 0 is
    the reset state, frame t the state after step t; the episode ends at termination or after
    ``horizon`` steps, so T = steps + 1. ``camera_name="track"`` is the models' tracking
    camera (the body stays in view); None gives gymnasium's v5 default camera. The video's
    frame rate is ``round(1 / dt)``, ``metadata["render_fps"]`` of the env.
    """
    p = np.atleast_1d(np.asarray(params, dtype=np.float64)).reshape(-1)
    env = LocomotionEnv(
        family,
        float(p[0]),
        render_mode="rgb_array",
        width=width,
        height=height,
        camera_name=camera_name,
    )
    try:
        obs, _ = env.reset(seed=seed)
        frames = [env.render()]
        for _ in range(horizon):
            x = obs if obs_perm is None else np.concatenate([obs, p])[obs_perm]
            obs, _, terminated, _, _ = env.step(policy(x))
            frames.append(env.render())
            if terminated:
                break
    finally:
        env.close()
    return np.stack(frames)


def _gl_context_class():
    """The GLContext class of the backend :func:`choose_headless_gl` picks. mujoco chooses its
    default (``mujoco.GLContext``) when it is first imported, before a run could set
    ``MUJOCO_GL``; the backend's own module is imported here instead, as gymnasium does."""
    backend = (choose_headless_gl() or "").lower()
    if backend == "egl":
        from mujoco.egl import GLContext
    elif backend == "osmesa":
        from mujoco.osmesa import GLContext
    else:
        from mujoco.glfw import GLContext
    return GLContext


class StateRenderer:
    """Off-screen RGB frames of a family's model at given joint positions: a recorded episode
    rendered after the fact (``qpos`` per step), with the model's ``"track"`` camera.

    Shadows and reflections are off: with Mesa's software rasteriser they cost 5-8x the rest
    of a frame. Its own model and data: the training simulator is never touched. ``close()``
    frees the OpenGL context.
    """

    def __init__(
        self, env_name: str, width: int = 160, height: int = 120, camera_name: str = "track"
    ):
        from dacorl.envs.locomotion import load_model

        self.model = load_model(env_name)
        self.width, self.height = int(width), int(height)
        vis = self.model.vis.global_  # the offscreen framebuffer must hold the frame
        vis.offwidth, vis.offheight = max(vis.offwidth, self.width), max(vis.offheight, self.height)
        self.data = mujoco.MjData(self.model)
        self._gl = _gl_context_class()(self.width, self.height)
        self._gl.make_current()
        self._ctx = mujoco.MjrContext(self.model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._ctx)
        self._scene = mujoco.MjvScene(self.model, maxgeom=1000)
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
            self._scene.flags[flag] = False
        self._opt = mujoco.MjvOption()
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._cam.fixedcamid = mujoco.mj_name2id(
            self.model, mujoco.mjtObj.mjOBJ_CAMERA, camera_name
        )
        self._rect = mujoco.MjrRect(0, 0, self.width, self.height)

    def render(self, qpos: np.ndarray) -> np.ndarray:
        """uint8 (T, height, width, 3): the model at each row of ``qpos`` (T, nq)."""
        qpos = np.atleast_2d(np.asarray(qpos, dtype=np.float64))
        out = np.empty((len(qpos), self.height, self.width, 3), dtype=np.uint8)
        self._gl.make_current()  # several renderers in one process
        for t, q in enumerate(qpos):
            self.data.qpos[:] = q
            mujoco.mj_forward(self.model, self.data)
            mujoco.mjv_updateScene(
                self.model,
                self.data,
                self._opt,
                None,
                self._cam,
                mujoco.mjtCatBit.mjCAT_ALL,
                self._scene,
            )
            mujoco.mjr_render(self._rect, self._scene, self._ctx)
            mujoco.mjr_readPixels(out[t], None, self._rect, self._ctx)
        return out[:, ::-1]  # OpenGL's rows run bottom-up

    def close(self) -> None:
        if self._gl is not None:
            self._gl.make_current()
            self._ctx.free()
            self._gl.free()
            self._gl = None
