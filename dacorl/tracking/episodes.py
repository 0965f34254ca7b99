"""``/episodes``: what the agent does, recorded at the end of each period.

For navigation, a few test episodes of the period's task, run with the head the method selects
for it at that test, as 2-D paths, with the task's goal and puddles: the record the rerun sink
draws in its behaviour view. For MuJoCo (locomotion), one such episode as its joint positions
per step (``qpos``, frame 0 the reset state) and forward velocities: small enough for the
MCAP record, and all the rerun sink needs to render it as video
(:mod:`dacorl.tracking.video`, ``tracking.video``). Other families return ``None``.

The episodes draw from their own random stream (``rng``: pass a dedicated learning stream, e.g.
``streams.learning(seed, "episodes", period)``) and use only ``method.act_selected``, which
draws from that generator: the run's other streams, and so its results, are unchanged.
"""

from __future__ import annotations

import numpy as np

from dacorl.envs.base import AugmentedBatch
from dacorl.rollout import collect

EPISODES = 3  # paths per period: about 2.4 kB each in run.rrd


def period_episodes(
    loop, test: dict, rng: np.random.Generator, episodes: int = EPISODES
) -> dict | None:
    """The ``/episodes`` record for the period ``test`` (the period's last ``/test`` record)
    ended; ``loop`` is the :class:`dacorl.loop.ContinualLoop` (its setup, method, settings)."""
    from dacorl.envs.locomotion import LocomotionFamily
    from dacorl.envs.navigation import PUDDLE_RADII, NavigationFamily, split_params

    family = loop.setup.family
    if isinstance(family, LocomotionFamily) and episodes > 0:
        return locomotion_episode(loop, test, rng)
    if not isinstance(family, NavigationFamily) or episodes <= 0:
        return None
    seq, p = loop.setup.tasks, int(test["period"])
    key = int(np.asarray(test["policy_keys"])[p])
    params = np.asarray(seq.params[p], dtype=np.float64)
    env = AugmentedBatch(family, np.repeat(params[None], episodes, axis=0), seq.perm, rng)
    keys = np.full(episodes, key)
    ro = collect(
        env, lambda o: loop.method.act_selected(o, keys, rng, loop.s.deterministic), family.horizon
    )
    inv = np.argsort(seq.perm)  # observations are concat(raw, params)[:, perm]
    raw = ro.obs[:, :, inv][:, :, :2]
    last = ro.last_obs[:, inv][:, :2]
    paths = [
        np.vstack([raw[ro.mask[:, b], b], last[b : b + 1]]).round(4).tolist()
        for b in range(episodes)
    ]
    goals, centres = split_params(family.nav_type, params)
    return {
        "global_iteration": int(test["global_iteration"]),
        "period": p,
        "task": p,
        "policy_keys": keys.tolist(),
        "returns": [round(float(x), 4) for x in ro.episode_returns],
        "paths": paths,
        "start": np.asarray(family.start, float).tolist(),
        "goal": goals[0].tolist(),
        "puddles": [] if centres is None else np.column_stack([centres[0], PUDDLE_RADII]).tolist(),
    }


class _Recorded:
    """An :class:`AugmentedBatch` of one episode that keeps the joint positions of each state
    (reset and after every step) and the forward velocity of each step."""

    def __init__(self, env: AugmentedBatch):
        self.env, self.size = env, env.size
        self.qpos: list[np.ndarray] = []
        self.velocity: list[float] = []

    def _keep(self) -> None:
        self.qpos.append(np.array(self.env.dynamics.qpos[0]))  # (B, nq): every simulator

    def reset(self) -> np.ndarray:
        obs = self.env.reset()
        self._keep()
        return obs

    def step(self, actions: np.ndarray, active: np.ndarray):
        out = self.env.step(actions, active)
        self._keep()
        self.velocity.append(float(self.env.dynamics.v_x[0]))
        return out


def locomotion_episode(loop, test: dict, rng: np.random.Generator) -> dict:
    """The ``/episodes`` record of a MuJoCo period: one test episode of its task with the head
    selected for it, as ``qpos`` (steps + 1 rows, 4 decimals) and ``x_velocity`` (steps)."""
    family = loop.setup.family
    seq, p = loop.setup.tasks, int(test["period"])
    key = int(np.asarray(test["policy_keys"])[p])
    params = np.asarray(seq.params[p], dtype=np.float64)
    env = _Recorded(AugmentedBatch(family, params[None], seq.perm, rng))
    keys = np.array([key])
    ro = collect(
        env,
        lambda o: loop.method.act_selected(o, keys, rng, loop.s.deterministic),
        family.horizon,
        record=False,
    )
    return {
        "global_iteration": int(test["global_iteration"]),
        "period": p,
        "task": p,
        "policy_keys": [key],
        "returns": [round(float(ro.episode_returns[0]), 4)],
        "env": family.name,
        "target_velocity": round(float(params[0]), 6),
        "dt": float(env.env.dynamics.dt),
        "horizon": int(family.horizon),
        "steps": len(env.velocity),
        "qpos": np.round(env.qpos, 4).tolist(),
        "x_velocity": np.round(env.velocity, 4).tolist(),
    }
