"""Typed schemas behind the Hydra config tree (``conf/``), and checks of values.

Every option file in ``conf/<group>/`` starts from the schema stored here under
``<group>/<name>_schema``, so a misspelt key or a wrong type fails at start with Hydra's
one-line error. Value ranges that a type cannot express are checked by :func:`validate`
before any work.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

from dacorl.methods.schemas import register_method_schemas


class ConfigError(ValueError):
    """A config value outside its allowed range; the message names the key."""


@dataclass
class EnvConfig:
    name: str = MISSING
    family: str = MISSING  # navigation | (later) locomotion
    nav_type: int = 0  # navigation only: 1, 2, 3
    horizon: int = 100


@dataclass
class AlgoConfig:
    name: str = MISSING
    hidden: int = 200
    gamma: float = 0.95
    batch_episodes: int = 16
    lr: float = 0.02
    optimizer: str = "sgd"
    max_grad_norm: float = 1.0


@dataclass
class PPOConfig(AlgoConfig):
    lr: float = 1e-3
    optimizer: str = "adam"
    epochs: int = 5
    clip: float = 0.2
    gae_lambda: float = 1.0
    normalize_advantages: bool = True
    baseline_ridge: float = 1e-5
    max_grad_norm: float = 0.0  # 0 = no clipping


@dataclass
class HeadInitConfig:
    name: str = MISSING


@dataclass
class ProtocolConfig:
    name: str = MISSING
    iterations_per_task: int = MISSING
    eval_every: int = MISSING


@dataclass
class TasksConfig:
    seed: int = 0
    num_tasks: int = 50
    cluster_sizes: list[int] = field(default_factory=lambda: [12, 12, 12, 14])
    num_unseen: int = 50
    cluster_std: float = 0.05
    min_center_distance: float = 0.2


@dataclass
class ContextConfig:
    alpha: float = 0.5
    sigma: float = 0.25
    feature_episodes: int = 16


@dataclass
class EvalConfig:
    episodes: int = 10
    deterministic: bool = False
    generalization_episodes: int = 100


@dataclass
class TrackingConfig:
    rerun: bool = True  # also write run.rrd (rerun-sdk); metrics.mcap is always written
    rerun_spawn: bool = False  # also stream to a live rerun viewer (needs a display)


@dataclass
class Config:
    env: EnvConfig = MISSING
    algo: AlgoConfig = MISSING
    method: Any = MISSING
    head_init: HeadInitConfig = MISSING
    protocol: ProtocolConfig = MISSING
    seed: int = 0
    tasks: TasksConfig = field(default_factory=TasksConfig)
    context: ContextConfig = field(default_factory=ContextConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    progress: bool = True
    resume: bool = False  # continue from the run directory's checkpoint


def register_configs() -> None:
    cs = ConfigStore.instance()
    cs.store(name="config_schema", node=Config)
    cs.store(group="env", name="env_schema", node=EnvConfig)
    cs.store(group="algo", name="algo_schema", node=AlgoConfig)
    cs.store(group="algo", name="ppo_schema", node=PPOConfig)
    register_method_schemas(cs)
    cs.store(group="head_init", name="head_init_schema", node=HeadInitConfig)
    cs.store(group="protocol", name="protocol_schema", node=ProtocolConfig)


HEAD_INITS = ("random", "random_head", "nearest_head")


def validate(cfg) -> None:
    """Raise ConfigError naming the key and the allowed values for the first bad value."""
    def bad(key, allowed, got):
        raise ConfigError(f"{key} must be {allowed} (got {got!r})")

    c, p, t, m = cfg.context, cfg.protocol, cfg.tasks, cfg.method
    if c.alpha < 0:
        bad("context.alpha", ">= 0", c.alpha)
    if c.sigma <= 0:
        bad("context.sigma", "> 0", c.sigma)
    if c.feature_episodes < 1:
        bad("context.feature_episodes", ">= 1", c.feature_episodes)
    if "kd_lambda" in m and not 0 <= m.kd_lambda <= 1:
        bad("method.kd_lambda", "in [0, 1]", m.kd_lambda)
    if "distill_states" in m and m.distill_states < 0:
        bad("method.distill_states", ">= 0 (0 = all states)", m.distill_states)
    if p.iterations_per_task < 1:
        bad("protocol.iterations_per_task", ">= 1", p.iterations_per_task)
    if p.eval_every < 1 or p.iterations_per_task % p.eval_every:
        bad("protocol.eval_every", f"a divisor of protocol.iterations_per_task "
            f"({p.iterations_per_task})", p.eval_every)
    total = sum(t.cluster_sizes)
    if not 1 <= t.num_tasks <= total:
        bad("tasks.num_tasks", f"in [1, {total}] (the sum of tasks.cluster_sizes)", t.num_tasks)
    if t.cluster_std < 0:
        bad("tasks.cluster_std", ">= 0", t.cluster_std)
    if t.num_unseen < 0:
        bad("tasks.num_unseen", ">= 0", t.num_unseen)
    if cfg.head_init.name not in HEAD_INITS:
        bad("head_init", f"one of {', '.join(HEAD_INITS)}", cfg.head_init.name)
    if cfg.eval.episodes < 1:
        bad("eval.episodes", ">= 1", cfg.eval.episodes)
    if cfg.eval.generalization_episodes < 0:
        bad("eval.generalization_episodes", ">= 0", cfg.eval.generalization_episodes)
    if cfg.algo.batch_episodes < 1:
        bad("algo.batch_episodes", ">= 1", cfg.algo.batch_episodes)


def check_writable(directory: str | os.PathLike) -> None:
    """Raise ConfigError unless ``directory`` exists writable or could be created."""
    d = Path(directory).absolute()
    probe = d
    while not probe.exists():
        probe = probe.parent
    try:  # really try: permission bits mean little to root, and /proc-like trees lie
        if not probe.is_dir():
            raise OSError(f"{probe} is not a directory")
        with tempfile.TemporaryFile(dir=probe):
            pass
        if probe != d:  # the part of the path to create must be creatable too
            trial = Path(tempfile.mkdtemp(dir=probe))
            trial.rmdir()
    except OSError as e:
        raise ConfigError(f"hydra.run.dir / hydra.sweep.dir must be a writable location "
                          f"(cannot write under {probe} for {d}: {e.strerror or e})") from None
