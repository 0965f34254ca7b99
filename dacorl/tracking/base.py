"""One place that logs: the runner emits each record once to a Tracker, which fans it out to
its sinks (the MCAP record today; rerun and others plug in as one more Sink)."""

from __future__ import annotations

import time
from abc import ABC, abstractmethod

#: topic -> JSON schema of its records; documented in docs/record.md.
TOPICS: dict[str, dict] = {
    "/train": {
        "title": "one policy iteration",
        "properties": {
            "global_iteration": {"type": "integer"},
            "period": {"type": "integer"},
            "iteration": {"type": "integer"},
            "context": {"type": "integer"},
            "train_return": {"type": "number"},
            "loss_rl": {"type": "number"},
            "loss_total": {"type": "number"},
            "grad_norm": {"type": "number"},
            "loss_distill": {"type": "number"},
            "loss_ewc": {"type": "number"},
            "reward_diff": {"type": "number"},
            "approx_kl": {"type": "number"},
            "clip_fraction": {"type": "number"},
            "entropy": {"type": "number"},
            "baseline_explained_variance": {"type": "number"},
            "wall_time_s": {"type": "number"},
        },
    },
    "/test": {
        "title": "one test on all tasks",
        "properties": {
            "global_iteration": {"type": "integer"},
            "period": {"type": "integer"},
            "iteration": {"type": "integer"},
            "returns": {"type": "array", "items": {"type": "number"}},
            "policy_keys": {"type": "array", "items": {"type": "integer"}},
            "R_ave": {"type": "number"},
            "R_bar_ave": {"type": "number"},
            "forgetting": {"type": ["number", "null"]},
            "wall_time_s": {"type": "number"},
        },
    },
    "/period": {
        "title": "context assignment at the start of a period",
        "properties": {
            "period": {"type": "integer"},
            "context": {"type": "integer"},
            "true_context": {"type": "integer"},
            "new_context": {"type": "boolean"},
            "num_contexts": {"type": "integer"},
            "posterior": {"type": "array", "items": {"type": "number"}},
            "posterior_new": {"type": "boolean"},
            "counts": {"type": "array", "items": {"type": "number"}},
            "centroids": {"type": "array", "items": {"type": "array"}},
            "feature": {"type": "array", "items": {"type": "number"}},
            "task_params": {"type": "array", "items": {"type": "number"}},
            "consolidations": {"type": "integer"},
            "log_likelihood": {"type": "array", "items": {"type": "number"}},
        },
    },
    "/event": {
        "title": "a discrete event: a new context, a detected shift, ...",
        "properties": {
            "global_iteration": {"type": "integer"},
            "kind": {"type": "string"},
            "text": {"type": "string"},
        },
    },
    "/episodes": {
        "title": "test episodes at the end of a period (navigation: 2-D paths; MuJoCo: the "
        "joint positions of one, rendered as video in run.rrd)",
        "properties": {
            "global_iteration": {"type": "integer"},
            "period": {"type": "integer"},
            "task": {"type": "integer"},
            "policy_keys": {"type": "array", "items": {"type": "integer"}},
            "returns": {"type": "array", "items": {"type": "number"}},
            "paths": {"type": "array", "items": {"type": "array"}},
            "start": {"type": "array", "items": {"type": "number"}},
            "goal": {"type": "array", "items": {"type": "number"}},
            "puddles": {"type": "array", "items": {"type": "array"}},
            "env": {"type": "string"},
            "target_velocity": {"type": "number"},
            "dt": {"type": "number"},
            "horizon": {"type": "integer"},
            "steps": {"type": "integer"},
            "qpos": {"type": "array", "items": {"type": "array"}},
            "x_velocity": {"type": "array", "items": {"type": "number"}},
        },
    },
    "/summary": {"title": "the run's summary.json, written once at the end", "properties": {}},
}


class Sink(ABC):
    @abstractmethod
    def metadata(self, name: str, data: dict[str, str]) -> None: ...

    @abstractmethod
    def log(self, topic: str, record: dict, time_ns: int) -> None: ...

    @abstractmethod
    def flush(self) -> None: ...

    @abstractmethod
    def close(self) -> None: ...


class Tracker:
    def __init__(self, sinks: list[Sink], counts: dict[str, int] | None = None):
        self.sinks = sinks
        # messages logged per topic, over all parts of a resumed run: a checkpoint stores
        # them, so a reader can drop what an earlier part logged after that checkpoint
        self.counts: dict[str, int] = dict(counts or {})

    def metadata(self, name: str, data: dict[str, str]) -> None:
        for s in self.sinks:
            s.metadata(name, data)

    def log(self, topic: str, record: dict) -> None:
        if topic not in TOPICS:
            raise KeyError(f"unknown topic {topic!r}; known: {', '.join(TOPICS)}")
        t = time.time_ns()
        self.counts[topic] = self.counts.get(topic, 0) + 1
        for s in self.sinks:
            s.log(topic, record, t)

    def flush(self) -> None:
        for s in self.sinks:
            s.flush()

    def close(self) -> None:
        """Close every sink, each in its own guard: one sink's failure (a full disk) neither
        hides another's nor leaves it open; the first error is raised after all tried."""
        errors = []
        for s in self.sinks:
            try:
                s.close()
            except Exception as e:  # noqa: BLE001 - re-raised below, after the others
                errors.append(e)
        if errors:
            raise errors[0]
