"""The one interface through which a continual-learning method plugs into the runner.

The runner owns the task sequence, rollouts, evaluation and logging; a method owns its
networks, its context model and its forgetting guard. Per period the runner calls
``start_period`` once, then ``act``/``update`` per policy iteration; at each test it asks
``select`` which policy to use on each test task and acts through ``act_selected``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from dacorl.context.features import Exploration
from dacorl.rollout import Rollout


class Method(ABC):
    name: str = ""
    #: whether the method needs random-exploration features of each task (SPEC 2.1)
    uses_features: bool = True

    def __init__(self):
        self.assignments: list[int] = []
        #: (kind, text) events for the run record (e.g. a detected shift); the runner drains
        #: this after every update and logs each to the ``/event`` topic.
        self.events: list[tuple[str, str]] = []

    @property
    @abstractmethod
    def num_contexts(self) -> int: ...

    @abstractmethod
    def start_period(self, period: int, exploration: Exploration | None, label: int) -> int:
        """Begin training on a new task; returns its context label z_t.

        ``exploration`` holds the random-policy episodes of this task (None when the method
        does not use them); ``label`` is the generating cluster, for the Oracle only.
        """

    @abstractmethod
    def act(self, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Training actions of the current period's policy."""

    @abstractmethod
    def update(self, rollout: Rollout) -> dict:
        """One policy iteration on the current task; returns named losses."""

    @abstractmethod
    def select(self, exploration: Exploration | None, labels: np.ndarray) -> np.ndarray:
        """Test-time policy key for each of N tasks, from their exploration (computed once
        per run) or, for the Oracle, their labels."""

    @abstractmethod
    def act_selected(
        self, obs: np.ndarray, keys: np.ndarray, rng: np.random.Generator, deterministic: bool
    ) -> np.ndarray:
        """Actions for a batch of test episodes, row i acting with policy ``keys[i]``."""

    def context_state(self) -> dict:
        """What the period record logs about the context model."""
        return {"num_contexts": self.num_contexts}

    def summary_extra(self) -> dict:
        """Method-specific keys added to summary.json (e.g. CRL-Unsup's detected shifts)."""
        return {}
