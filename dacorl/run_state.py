"""The state of a run between two iterations: what the continual loop advances and what a
checkpoint holds (with the method's own state), as plain data, versioned."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from dacorl import streams
from dacorl.state import from_plain, to_plain

RUN_STATE_VERSION = 1


def _episodes() -> dict[str, int]:
    return {"context_detection": 0, "policy_learning": 0, "evaluation": 0, "test_selection": 0}


@dataclass
class RunState:
    rng: np.random.Generator  # training rollouts
    feat_rng: np.random.Generator  # each period's context-detection exploration
    transfer: np.ndarray  # (T, T): R_i(j), returns on task i after training period j
    period: int = 0  # the period being trained (== T when every period is done)
    iteration: int = 0  # iterations done in that period
    context: int = 0  # its context label z_t
    part: int = 0  # 0, then +1 per resume
    elapsed_s: float = 0.0  # wall time of the earlier parts
    n_tests: int = 0
    env_steps: int = 0
    r_ave: list[float] = field(default_factory=list)  # R_ave of each test
    eval_iters: list[int] = field(default_factory=list)  # the global iteration of each test
    initial: list[float] = field(default_factory=list)  # each period's first training return
    episodes: dict[str, int] = field(default_factory=_episodes)
    log_counts: dict[str, int] = field(default_factory=dict)  # messages per topic, all parts

    @classmethod
    def fresh(cls, seed: int, num_tasks: int) -> RunState:
        return cls(
            rng=streams.learning(seed, "rollouts"),
            feat_rng=streams.learning(seed, "detection"),
            transfer=np.full((num_tasks, num_tasks), np.nan),
        )

    def global_iteration(self, iterations_per_task: int) -> int:
        return self.period * iterations_per_task + self.iteration

    def to_plain(self) -> dict:
        return {
            "version": RUN_STATE_VERSION,
            **{f.name: to_plain(getattr(self, f.name)) for f in fields(self)},
        }

    @classmethod
    def from_plain(cls, data: dict) -> RunState:
        if data.get("version") != RUN_STATE_VERSION:
            raise ValueError(
                f"run state version {data.get('version')!r}, this platform "
                f"reads {RUN_STATE_VERSION}"
            )
        return cls(**{f.name: from_plain(data[f.name]) for f in fields(cls)})
