"""Base RL algorithms. Each takes a policy and runs one policy iteration per ``update``."""

from __future__ import annotations

from dacorl.algos.ppo import PPO
from dacorl.algos.reinforce import Reinforce

ALGOS = {"reinforce": Reinforce, "ppo": PPO}


def make_algo(cfg, policy):
    if cfg.name not in ALGOS:
        raise ValueError(f"algo must be one of: {', '.join(ALGOS)} (got {cfg.name!r})")
    return ALGOS[cfg.name](cfg, policy)
