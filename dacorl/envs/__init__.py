"""Environment families: navigation (REINFORCE) and, later, MuJoCo locomotion (PPO)."""

from __future__ import annotations

from dacorl.envs.base import AugmentedBatch, BatchDynamics, TaskFamily
from dacorl.envs.navigation import NavigationFamily

__all__ = ["AugmentedBatch", "BatchDynamics", "TaskFamily", "make_family", "register_gym_envs"]


def make_family(env_cfg) -> TaskFamily:
    """The task family an ``env`` config option describes."""
    if env_cfg.family == "navigation":
        return NavigationFamily(int(env_cfg.nav_type), horizon=int(env_cfg.horizon))
    raise ValueError(f"env.family must be one of: navigation (got {env_cfg.family!r})")


def register_gym_envs() -> None:
    import gymnasium as gym

    if "dacorl/Navigation-v0" not in gym.registry:
        gym.register("dacorl/Navigation-v0", entry_point="dacorl.envs.navigation:NavigationEnv",
                     max_episode_steps=100)
