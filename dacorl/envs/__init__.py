"""Environment families: navigation (REINFORCE) and, later, MuJoCo locomotion (PPO)."""

from __future__ import annotations

from dacorl.envs.base import AugmentedBatch, BatchDynamics, TaskFamily
from dacorl.envs.navigation import NavigationFamily

__all__ = ["AugmentedBatch", "BatchDynamics", "TaskFamily", "make_family", "register_gym_envs"]


def make_family(env_cfg) -> TaskFamily:
    """The task family an ``env`` config option describes."""
    if env_cfg.family == "navigation":
        return NavigationFamily(int(env_cfg.nav_type), horizon=int(env_cfg.horizon))
    if env_cfg.family == "locomotion":
        # imported here: navigation runs need neither mujoco nor its models
        from dacorl.envs.locomotion import LocomotionFamily

        return LocomotionFamily(str(env_cfg.name), horizon=int(env_cfg.horizon))
    raise ValueError(f"env.family must be one of: navigation, locomotion "
                     f"(got {env_cfg.family!r})")


def register_gym_envs() -> None:
    import gymnasium as gym

    if "dacorl/Navigation-v0" not in gym.registry:
        gym.register("dacorl/Navigation-v0", entry_point="dacorl.envs.navigation:NavigationEnv",
                     max_episode_steps=100)
    # Single-task locomotion at a target velocity: gymnasium.make(id, target_velocity=v).
    for env_id, name in (("dacorl/HopperVel-v0", "hopper"),
                         ("dacorl/HalfCheetahVel-v0", "halfcheetah"),
                         ("dacorl/AntVel-v0", "ant")):
        if env_id not in gym.registry:
            gym.register(env_id, entry_point="dacorl.envs.locomotion:LocomotionEnv",
                         kwargs={"env_name": name}, max_episode_steps=100)
