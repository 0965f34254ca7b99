"""Batched episode collection: all episodes of an iteration (or of a test) in one loop."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from dacorl.envs.base import AugmentedBatch


@dataclass
class Rollout:
    obs: np.ndarray  # (H, B, obs_dim) observation at which each action was taken
    actions: np.ndarray  # (H, B, act_dim) the sampled (unclipped) actions
    rewards: np.ndarray  # (H, B), 0 after an episode ended
    mask: np.ndarray  # (H, B) bool, true where the step happened
    last_obs: np.ndarray  # (B, obs_dim) observation after the final step of each episode

    @property
    def episode_returns(self) -> np.ndarray:
        """Undiscounted return of each episode (B,)."""
        return self.rewards.sum(axis=0)

    @property
    def num_steps(self) -> int:
        return int(self.mask.sum())

    def discounted_returns(self, gamma: float) -> np.ndarray:
        """Discounted return-to-go G_t for every step (H, B); zero past the episode end."""
        g = np.zeros_like(self.rewards)
        acc = np.zeros(self.rewards.shape[1])
        for t in range(len(self.rewards) - 1, -1, -1):
            acc = self.rewards[t] + gamma * acc
            g[t] = acc
        return g * self.mask


def collect(
    env: AugmentedBatch, act: Callable[[np.ndarray], np.ndarray], horizon: int, record: bool = True
) -> Rollout:
    """Run ``env.size`` episodes for at most ``horizon`` steps with the policy ``act``.

    ``act`` maps observations (B, obs_dim) to actions (B, act_dim). The loop stops as soon as
    every episode has terminated. With ``record=False`` only rewards, mask and the mean-feature
    statistics are kept (evaluation and context features need no trajectories).
    """
    b = env.size
    obs = env.reset()
    active = np.ones(b, dtype=bool)
    rewards = np.zeros((horizon, b))
    mask = np.zeros((horizon, b), dtype=bool)
    obs_buf = np.zeros((horizon, b, obs.shape[1])) if record else None
    act_buf = None
    last = obs
    steps = 0
    for t in range(horizon):
        a = act(obs)
        if record:
            if act_buf is None:
                act_buf = np.zeros((horizon, b, a.shape[1]))
            obs_buf[t] = obs
            act_buf[t] = a
        next_obs, r, terminated = env.step(a, active)
        rewards[t] = np.where(active, r, 0.0)
        mask[t] = active
        last = np.where(active[:, None], next_obs, last)
        active = active & ~terminated
        obs = next_obs
        steps = t + 1
        if not active.any():
            break
    if record:
        obs_buf, act_buf = obs_buf[:steps], act_buf[:steps]
    return Rollout(obs_buf, act_buf, rewards[:steps], mask[:steps], last)
