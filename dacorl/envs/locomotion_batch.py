"""The batched Hopper and HalfCheetah simulator on MuJoCo's batch API (``mujoco.batch``).

:class:`BatchLocomotionDynamics` is :class:`~dacorl.envs.locomotion.LocomotionDynamics` (the
same observations, rewards and terminations, computed by the same vectorised code) with the
B ``MjData`` and their per-episode Python loop replaced by one ``mujoco.batch.Batch`` on one
thread: one C call steps the active episodes (``mj_step`` with ``nstep=frame_skip`` each, the
others untouched), and ``qpos``, ``qvel`` and the torso's ``xpos`` are live ``(B, ...)``
arrays over the batch's state rows and outputs, read without a copy per episode. MuJoCo
documents the batch as bit-identical to a loop over one ``MjData`` per simulation (it loads
each simulation's integration state into an ``MjData``, steps it and saves it back), and
``tests/dacorl/envs/test_locomotion_batch.py`` checks that it is, step for step, against
:class:`LocomotionDynamics`. Derived fields lag the state by one substep, as ``d.xpos`` after
``mj_step`` does, which is what LLIRL's HalfCheetah observes.

Ant keeps the ``MjData`` loop: its observation needs ``mj_rnePostConstraint`` after each step
(``cfrc_ext``), which the batch does not run; and the gymnasium env (B = 1) keeps it too, since
gymnasium's ``MujocoEnv`` exposes the ``MjData`` it steps.
"""

from __future__ import annotations

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from dacorl.envs.locomotion import LocomotionDynamics, reset_draws

BATCHED = ("hopper", "halfcheetah")


class BatchLocomotionDynamics(LocomotionDynamics):
    """B episodes of Hopper or HalfCheetah stepped in one ``mujoco.batch`` call."""

    def __init__(
        self, name: str, model: mujoco.MjModel, params: np.ndarray, rng: np.random.Generator
    ):
        if name not in BATCHED:
            raise ValueError(f"the batch API serves {', '.join(BATCHED)} (got {name!r})")
        self._init_common(name, model, params, rng)
        self.batch = mjbatch.Batch(model, self.size, nthread=1)
        self.qpos = self.batch.bind("qpos")  # views of the state rows
        self.qvel = self.batch.bind("qvel")
        self._ctrl_rows = self.batch.bind("ctrl")
        if self._cheetah:  # an output, refreshed after every call on a simulation
            self.torso_xpos = self.batch.bind("xpos")[:, self.torso]
        else:  # Hopper observes and measures qpos alone
            self.torso_xpos = np.zeros((self.size, 3))
        self.datas = []  # no MjData per episode

    def _read(self, b: int) -> None:  # the arrays are live: nothing to copy
        return None

    def reset(self) -> np.ndarray:
        qpos, qvel = reset_draws(self.model, self.spec, self.size, self.rng)
        self.batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)  # mj_resetData of each episode
        self.qpos[:] = qpos
        self.qvel[:] = qvel
        self.batch.forward()  # mj_forward: xpos consistent with the new state
        self.x = self._forward_position()
        return self.observe()

    def step(
        self, actions: np.ndarray, active: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # every row's ctrl is written; finished episodes are not stepped again before a reset
        np.clip(actions, -1.0, 1.0, out=self._ctrl_rows)
        self.batch.step(np.asarray(active, dtype=bool), nstep=self.spec.frame_skip)
        x_after = self._forward_position()
        self.v_x = (x_after - self.x) / self.dt
        self.x = x_after
        return self.observe(), self.reward(self.v_x), self.terminated()
