"""DaCoRL platform: continual RL in dynamic environments (see README)."""

from dacorl.envs import register_gym_envs

__version__ = "0.1.0"

register_gym_envs()
