"""What every environment family provides to the platform.

A *family* is a parametric set of tasks (navigation goals, puddles, target velocities). Training
and evaluation never go through per-env Python objects: a family builds one batched simulator
for B episodes at once, each episode with its own task parameter vector. Observation
augmentation (SPEC 1.1) is applied here, once, for every family.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


class BatchDynamics(ABC):
    """B independent episodes stepped in one call, with raw (un-augmented) observations."""

    @abstractmethod
    def reset(self) -> np.ndarray:
        """Start all B episodes; returns raw observations (B, raw_obs_dim)."""

    @abstractmethod
    def step(
        self, actions: np.ndarray, active: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance the episodes where ``active`` is true.

        Returns raw observations (B, raw_obs_dim), rewards (B,) and terminated flags (B,).
        Entries of inactive episodes are unspecified and ignored by the caller.
        """


class TaskFamily(ABC):
    """A parametric family of tasks and its batched simulator."""

    name: str
    raw_obs_dim: int
    act_dim: int
    param_dim: int
    horizon: int
    param_low: np.ndarray
    param_high: np.ndarray
    action_low: np.ndarray
    action_high: np.ndarray

    @property
    def obs_dim(self) -> int:
        """Size of the augmented observation: raw observation plus task parameters."""
        return self.raw_obs_dim + self.param_dim

    def is_valid(self, params: np.ndarray) -> bool:
        """Whether a sampled task parameter vector is admissible (e.g. puddles off the start)."""
        return True

    @abstractmethod
    def make_dynamics(self, params: np.ndarray, rng: np.random.Generator) -> BatchDynamics:
        """A simulator for ``len(params)`` episodes; episode b runs the task ``params[b]``."""


class AugmentedBatch:
    """Batched episodes whose observations are ``concat(raw_obs, params)[:, perm]`` (SPEC 1.1)."""

    def __init__(
        self, family: TaskFamily, params: np.ndarray, perm: np.ndarray, rng: np.random.Generator
    ):
        self.family = family
        self.params = np.asarray(params, dtype=np.float64)
        self.perm = perm
        self.size = len(self.params)
        self.dynamics = family.make_dynamics(self.params, rng)

    def augment(self, raw: np.ndarray) -> np.ndarray:
        return np.concatenate([raw, self.params], axis=1)[:, self.perm]

    def reset(self) -> np.ndarray:
        return self.augment(self.dynamics.reset())

    def step(self, actions: np.ndarray, active: np.ndarray):
        raw, reward, terminated = self.dynamics.step(actions, active)
        return self.augment(raw), reward, terminated
