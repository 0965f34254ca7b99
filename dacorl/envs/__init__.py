"""Environment families by ``env.family`` (dacorl.registry.ENV_FAMILIES): navigation
(REINFORCE) and MuJoCo locomotion (PPO)."""

from __future__ import annotations

from collections.abc import Callable

from dacorl.envs.base import AugmentedBatch, BatchDynamics, TaskFamily
from dacorl.envs.navigation import NavigationFamily
from dacorl.registry import ENV_FAMILIES

__all__ = [
    "AugmentedBatch",
    "BatchDynamics",
    "TaskFamily",
    "make_family",
    "register_family",
    "register_gym_envs",
]


def _navigation(env_cfg) -> TaskFamily:
    return NavigationFamily(int(env_cfg.nav_type), horizon=int(env_cfg.horizon))


def _locomotion(env_cfg) -> TaskFamily:
    # imported here: navigation runs need neither mujoco nor its models
    from dacorl.envs.locomotion import LocomotionFamily

    return LocomotionFamily(str(env_cfg.name), horizon=int(env_cfg.horizon))


#: env.family -> builder of its TaskFamily from the env config (names: dacorl.registry)
FAMILY_BUILDERS: dict[str, Callable] = {"navigation": _navigation, "locomotion": _locomotion}


def register_family(name: str, about: str, builder: Callable) -> None:
    """Add an env family (a plug-in or a test): ``builder(env_cfg) -> TaskFamily``."""
    ENV_FAMILIES[name] = about
    FAMILY_BUILDERS[name] = builder


def make_family(env_cfg) -> TaskFamily:
    """The task family an ``env`` config option describes."""
    builder = FAMILY_BUILDERS.get(env_cfg.family)
    if builder is None:
        raise ValueError(
            f"env.family must be one of: {', '.join(ENV_FAMILIES)} (got {env_cfg.family!r})"
        )
    return builder(env_cfg)


def register_gym_envs() -> None:
    import gymnasium as gym

    if "dacorl/Navigation-v0" not in gym.registry:
        gym.register(
            "dacorl/Navigation-v0",
            entry_point="dacorl.envs.navigation:NavigationEnv",
            max_episode_steps=100,
        )
    # Single-task locomotion at a target velocity: gymnasium.make(id, target_velocity=v).
    for env_id, name in (
        ("dacorl/HopperVel-v0", "hopper"),
        ("dacorl/HalfCheetahVel-v0", "halfcheetah"),
        ("dacorl/AntVel-v0", "ant"),
    ):
        if env_id not in gym.registry:
            gym.register(
                env_id,
                entry_point="dacorl.envs.locomotion_gym:LocomotionEnv",
                kwargs={"env_name": name},
                max_episode_steps=100,
            )
