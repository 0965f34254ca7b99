"""Random exploration of tasks and the features built from it (SPEC 2.1, Alg. 2, Eq. 6)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dacorl.envs.base import AugmentedBatch, TaskFamily
from dacorl.rollout import Rollout, collect


@dataclass
class Exploration:
    """Uniform-random-policy episodes of N tasks, ``episodes`` each, and their features.

    ``rollout`` holds the N * episodes episodes, task-major (episodes of task i are the columns
    ``i * episodes ... (i + 1) * episodes - 1``). ``features[i]`` is the mean augmented
    observation visited on task i, all observations (the last one included) pooled.
    """

    features: np.ndarray  # (N, obs_dim)
    rollout: Rollout
    episodes: int
    #: positions of the raw observation's entries in the augmented one (``obs[..., raw_index]``
    #: is the raw observation, task parameters removed; LLIRL's environment models use it)
    raw_index: np.ndarray | None = None

    @property
    def num_tasks(self) -> int:
        return len(self.features)

    def task_rollout(self, i: int) -> Rollout:
        cols = slice(i * self.episodes, (i + 1) * self.episodes)
        r = self.rollout
        return Rollout(
            r.obs[:, cols],
            r.actions[:, cols],
            r.rewards[:, cols],
            r.mask[:, cols],
            r.last_obs[cols],
        )


def explore(
    family: TaskFamily,
    params: np.ndarray,
    perm: np.ndarray,
    episodes: int,
    rng: np.random.Generator,
) -> Exploration:
    """Run ``episodes`` uniform-random episodes on each task in ``params`` (N, p), one batch."""
    params = np.atleast_2d(params)
    n = len(params)
    env = AugmentedBatch(family, np.repeat(params, episodes, axis=0), perm, rng)
    low, high = family.action_low, family.action_high

    def act(obs):
        return rng.uniform(low, high, size=(len(obs), family.act_dim))

    ro = collect(env, act, family.horizon)
    sums = (ro.obs * ro.mask[..., None]).sum(axis=0) + ro.last_obs  # (N*episodes, d)
    counts = ro.mask.sum(axis=0) + 1
    sums = sums.reshape(n, episodes, -1).sum(axis=1)
    counts = counts.reshape(n, episodes).sum(axis=1)
    raw_index = np.argsort(perm)[: family.raw_obs_dim]  # inverts AugmentedBatch.augment
    return Exploration(sums / counts[:, None], ro, episodes, raw_index)
