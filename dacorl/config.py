"""Typed schemas behind the Hydra config tree (``conf/``); the checks of values are re-exported.

Every option file in ``conf/<group>/`` starts from the schema stored here under
``<group>/<name>_schema``, so a misspelt key or a wrong type fails at start with Hydra's
one-line error. Value ranges that a type cannot express are checked by :func:`validate`
(:mod:`dacorl.config_checks`, importable from here as before) before any work.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig

from dacorl.config_checks import (
    CONTEXT_FEATURES,
    ENV_MODEL_RANGES,
    RANGES,
    SEED_MAX,
    ConfigError,
    check_writable,
    validate,
)
from dacorl.methods.schemas import register_method_schemas

__all__ = [
    "CONTEXT_FEATURES",
    "ENV_MODEL_RANGES",
    "RANGES",
    "SEED_MAX",
    "CONF_DIR",
    "AlgoConfig",
    "Config",
    "ConfigError",
    "ContextConfig",
    "EnvConfig",
    "EvalConfig",
    "HeadInitConfig",
    "PPOConfig",
    "ProtocolConfig",
    "ReinforceConfig",
    "TasksConfig",
    "TrackingConfig",
    "VideoConfig",
    "check_writable",
    "compose_config",
    "register_configs",
    "validate",
]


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
class ReinforceConfig(AlgoConfig):
    # "none": the paper's (Table IX) and LLIRL's REINFORCE; "linear": a named variant that
    # subtracts LLIRL's linear feature baseline (dacorl/algos/baseline.py) from the returns
    baseline: str = "none"
    baseline_ridge: float = 1e-5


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
    # the CRP detector's feature space: "mean" = Eq. 6 as SPEC 2.2 pins it; "standardized" =
    # each dimension divided by the std of the exploration observations seen so far (a
    # label-free extension, docs/hyperparameters.md "Feature scaling on locomotion")
    features: str = "mean"


@dataclass
class EvalConfig:
    episodes: int = 10
    deterministic: bool = False
    generalization_episodes: int = 100


@dataclass
class VideoConfig:
    """MuJoCo: one test episode per period rendered into run.rrd as JPEG frames
    (``behaviour/video``; docs/record.md). Budget: at most ``max_kb`` kB per period."""

    enabled: bool = True
    width: int = 160
    height: int = 120
    max_frames: int = 40  # frames per episode, evenly spaced (first and last kept)
    jpeg_quality: int = 60
    max_kb: int = 120  # per period; frames are dropped (every other) until they fit


@dataclass
class TrackingConfig:
    sinks: list[str] = field(default_factory=lambda: ["mcap", "rerun"])  # registry.SINKS
    rerun: bool = True  # false: leave out the rerun sink (run.rrd); metrics.mcap stays
    rerun_spawn: bool = False  # also stream to a live rerun viewer (needs a display)
    video: VideoConfig = field(default_factory=VideoConfig)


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
    cs.store(group="schema/env", name="env", node=EnvConfig)
    cs.store(group="schema/algo", name="algo", node=AlgoConfig)
    cs.store(group="schema/algo", name="reinforce", node=ReinforceConfig)
    cs.store(group="schema/algo", name="ppo", node=PPOConfig)
    register_method_schemas(cs)
    cs.store(group="schema/head_init", name="head_init", node=HeadInitConfig)
    cs.store(group="schema/protocol", name="protocol", node=ProtocolConfig)


#: the config tree (``conf/``) that launch/train.py composes
CONF_DIR = Path(__file__).resolve().parents[1] / "conf"


def compose_config(overrides: list[str]) -> DictConfig:
    """The main config composed with ``overrides``, as ``launch/train.py`` composes it (no
    ``hydra`` node). Raises ``RuntimeError`` if Hydra is initialised already (inside a Hydra app,
    or another ``initialize`` context): its search path may not be this tree's."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    if GlobalHydra.instance().is_initialized():
        raise RuntimeError("Hydra is initialised already: compose from its own context")
    register_configs()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="config", overrides=overrides)
