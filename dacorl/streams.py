"""The one table of random streams: every generator a run draws from, by name.

A run's learning streams are ``np.random.default_rng([seed, n])`` for the stream number ``n``
below (tests have ``[seed, 4, k]``: one per test). The task sequence's streams are keyed by
the env and ``tasks.seed`` instead, so that every method and learning seed sees the same
dynamic environment. Numbers are what every published run used: never renumber one (a new
stream takes a new number). Torch's global generator is seeded with ``seed`` once, before
the method is built (network initialisation, new heads).
"""

from __future__ import annotations

import zlib

import numpy as np

#: learning streams: name -> n in default_rng([seed, n])
LEARNING: dict[str, int] = {
    "rollouts": 0,  # training rollouts (actions, start states)
    "method": 1,  # the method's own draws: head choice, distillation subsamples, LLIRL's models
    "detection": 2,  # each period's random-policy exploration for context detection (SPEC 2.1)
    "test_selection": 3,  # the exploration of the test (and unseen) tasks, once per run
    "tests": 4,  # evaluation episodes, one sub-stream per test: [seed, 4, k]
    "generalization": 5,  # the unseen tasks' evaluation at the end
    "episodes": 6,  # the record's test episodes at each period's end: [seed, 6, period]
}
#: task-sequence streams: name -> n in default_rng([crc32(env name), tasks.seed, n])
TASKS: dict[str, int] = {"sequence": 0, "unseen": 1, "permutation": 2}


def learning(seed: int, name: str, *sub: int) -> np.random.Generator:
    """The learning stream ``name`` of learning seed ``seed`` (``sub``: e.g. the test index)."""
    return np.random.default_rng([int(seed), LEARNING[name], *(int(s) for s in sub)])


def tasks(env_name: str, tasks_seed: int, name: str) -> np.random.Generator:
    """A task-sequence stream; crc32 is stable across processes (``hash`` is salted)."""
    return np.random.default_rng([zlib.crc32(env_name.encode()), int(tasks_seed), TASKS[name]])
