"""Testing a method on many tasks at once (SPEC 5): all episodes of all tasks in one batch."""

from __future__ import annotations

import numpy as np

from dacorl.envs.base import AugmentedBatch, TaskFamily
from dacorl.methods.base import Method
from dacorl.rollout import collect


def evaluate(
    method: Method,
    family: TaskFamily,
    params: np.ndarray,
    perm: np.ndarray,
    keys: np.ndarray,
    episodes: int,
    rng: np.random.Generator,
    deterministic: bool = False,
) -> np.ndarray:
    """Mean undiscounted return of ``episodes`` test episodes on each task (N,).

    Task i is run with the policy ``keys[i]`` chosen by ``method.select``.
    """
    n = len(params)
    keys = np.asarray(keys)
    order = np.argsort(keys, kind="stable")  # rows grouped by policy: one slice per policy
    env = AugmentedBatch(family, np.repeat(params[order], episodes, axis=0), perm, rng)
    rows = np.repeat(keys[order], episodes)

    def act(obs):
        return method.act_selected(obs, rows, rng, deterministic)

    ro = collect(env, act, family.horizon, record=False)
    out = np.empty(n)
    out[order] = ro.episode_returns.reshape(n, episodes).mean(axis=1)
    return out
