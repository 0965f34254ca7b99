"""Typed schemas behind the Hydra config tree (``conf/``), and checks of values.

Every option file in ``conf/<group>/`` starts from the schema stored here under
``<group>/<name>_schema``, so a misspelt key or a wrong type fails at start with Hydra's
one-line error. Value ranges that a type cannot express are checked by :func:`validate`
before any work.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, ListConfig, OmegaConf

from dacorl.methods.schemas import LLIRL_TARGETS, LLIRL_VARIANTS, register_method_schemas
from dacorl.registry import ENV_FAMILIES, HEAD_INITS, SINKS, composition_problem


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
    max_grad_norm: float = 1.0  # LLIRL clips every PPO step to norm 1.0; 0 = no clipping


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
    sinks: list[str] = field(default_factory=lambda: ["mcap", "rerun"])  # registry.SINKS
    rerun: bool = True  # false: leave out the rerun sink (run.rrd); metrics.mcap stays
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


#: learning and task seeds: numpy's legacy range, which torch.manual_seed accepts too
SEED_MAX = 2**32 - 1


def _numeric_leaves(cfg, prefix: str = ""):
    """(dotted key, value) of every float leaf of the config (ints cannot be NaN or inf)."""
    items = cfg.items() if isinstance(cfg, DictConfig | dict) else enumerate(cfg)
    for k, v in items:
        key = f"{prefix}{k}"
        if isinstance(v, DictConfig | ListConfig):
            yield from _numeric_leaves(v, key + ".")
        elif isinstance(v, float):
            yield key, v


def validate(cfg) -> None:
    """Raise ConfigError naming the key and the allowed values for the first bad value."""
    def bad(key, allowed, got):
        raise ConfigError(f"{key} must be {allowed} (got {got!r})")

    c, p, t, m = cfg.context, cfg.protocol, cfg.tasks, cfg.method
    experiment = {k: cfg[k] for k in cfg if k != "hydra"}  # Hydra's own node is not ours
    for key, value in _numeric_leaves(experiment):  # NaN, inf would run to "finished" nonsense
        if not math.isfinite(value):
            bad(key, "a finite number", value)
    for key in ("seed", "tasks.seed"):
        v = OmegaConf.select(cfg, key)
        if not 0 <= v <= SEED_MAX:
            bad(key, f"an integer in [0, {SEED_MAX}]", v)
    a = cfg.algo
    if not 0 < a.gamma <= 1:
        bad("algo.gamma", "in (0, 1]", a.gamma)
    if a.hidden < 1:
        bad("algo.hidden", ">= 1", a.hidden)
    if a.lr <= 0:
        bad("algo.lr", "> 0", a.lr)
    if a.max_grad_norm < 0:
        bad("algo.max_grad_norm", ">= 0 (0 = no clipping)", a.max_grad_norm)
    if "epochs" in a and a.epochs < 1:
        bad("algo.epochs", ">= 1", a.epochs)
    if "clip" in a and a.clip <= 0:
        bad("algo.clip", "> 0", a.clip)
    if "gae_lambda" in a and not 0 <= a.gae_lambda <= 1:
        bad("algo.gae_lambda", "in [0, 1]", a.gae_lambda)
    if t.min_center_distance < 0:
        bad("tasks.min_center_distance", ">= 0", t.min_center_distance)
    if not t.cluster_sizes or min(t.cluster_sizes) < 1:
        bad("tasks.cluster_sizes", "a non-empty list of integers >= 1", list(t.cluster_sizes))
    if c.alpha < 0:
        bad("context.alpha", ">= 0", c.alpha)
    if c.sigma <= 0:
        bad("context.sigma", "> 0", c.sigma)
    if c.feature_episodes < 1:
        bad("context.feature_episodes", ">= 1", c.feature_episodes)
    if "kd_lambda" in m and not 0 <= m.kd_lambda <= 1:
        bad("method.kd_lambda", "in [0, 1]", m.kd_lambda)
    if "num_contexts" in m and m.num_contexts != "auto" and not (
            isinstance(m.num_contexts, int) and not isinstance(m.num_contexts, bool)
            and m.num_contexts >= 1):
        bad("method.num_contexts", "auto or an integer >= 1", m.num_contexts)
    sinks = list(cfg.tracking.sinks)
    if "mcap" not in sinks or any(s not in SINKS for s in sinks) or len(set(sinks)) < len(sinks):
        bad("tracking.sinks", f"a list of {', '.join(SINKS)} without repeats, mcap included "
            "(the canonical record)", sinks)
    if cfg.env.family not in ENV_FAMILIES:
        bad("env.family", f"one of {', '.join(ENV_FAMILIES)}", cfg.env.family)
    problem = composition_problem(m)
    if problem:
        raise ConfigError(problem)
    if m.ewc_trigger not in ("period", "shift"):
        bad("method.ewc_trigger", "one of period, shift", m.ewc_trigger)
    if m.ewc_trigger == "shift" and "ewc" in m.guards and m.context_model != "reward_shift":
        bad("method.ewc_trigger", "period unless method.context_model=reward_shift (only it "
            "detects shifts)", m.ewc_trigger)
    needs = {"reward_shift": "long_window", "env_models": "variant", "kmeans": "num_contexts"}
    if m.context_model in needs and needs[m.context_model] not in m:
        raise ConfigError(f"method.context_model={m.context_model} needs its keys (e.g. "
                          f"method.{needs[m.context_model]}): start from the method that uses "
                          "it (method=crlunsup_ewc, llirl or cdkd) and rename it")
    if m.context_model == "env_models":
        if m.variant not in LLIRL_VARIANTS:
            bad("method.variant", f"one of {', '.join(LLIRL_VARIANTS)}", m.variant)
        if m.target is not None and m.target not in LLIRL_TARGETS:
            bad("method.target", f"one of {', '.join(LLIRL_TARGETS)} (or null)", m.target)
        for key in ("sigma", "concentration", "model_lr"):
            if m[key] <= 0:
                bad(f"method.{key}", "> 0", m[key])
        for key in ("window", "window_stride", "model_hidden", "model_batch"):
            if m[key] < 1:
                bad(f"method.{key}", ">= 1", m[key])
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
