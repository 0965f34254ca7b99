"""Typed schemas of the ``method`` config options (``conf/method/*.yaml`` start from these)."""

from __future__ import annotations

from dataclasses import dataclass, field

from omegaconf import MISSING


@dataclass
class Assumes:
    task_labels: bool = False  # the method is told each task's context label (Oracle)
    num_contexts: bool = False  # the method is told the number of contexts in advance (CDKD)


@dataclass
class MethodConfig:
    name: str = MISSING
    assumes: Assumes = field(default_factory=Assumes)


@dataclass
class DistillMethodConfig(MethodConfig):
    kd_lambda: float = 1.0
    distill_current_head: bool = False
    distill_states: int = 256


@dataclass
class EWCFamilyDefaults:
    threshold: float = MISSING  # diff = mean(short) - mean(long) below this is a shift
    lambda_ewc: float = MISSING


@dataclass
class CRLUnsupConfig(MethodConfig):
    long_window: int = 50
    short_window: int = 6
    cooldown: int = 50  # updates after a detection during which no other one can fire
    threshold: float | None = None  # null: per_family[env.family].threshold
    lambda_ewc: float | None = None  # null: per_family[env.family].lambda_ewc
    per_family: dict[str, EWCFamilyDefaults] = field(default_factory=dict)


@dataclass
class CDKDConfig(DistillMethodConfig):
    num_contexts: int | None = None  # K; null: num_contexts_per_env[env.name]
    num_contexts_per_env: dict[str, int] = field(default_factory=dict)


@dataclass
class LLIRLConfig(MethodConfig):
    window: int = 4  # H consecutive (state, action) pairs per model input
    window_stride: int = 4  # a window starts every this many steps (4: non-overlapping)
    target: str | None = None  # reward | next_state | both; null: targets[env.name/family]
    targets: dict[str, str] = field(default_factory=dict)
    model_hidden: int = 200
    sigma: float = 0.25  # std of the Gaussian residual likelihood
    concentration: float = 1.0  # CRP concentration
    model_lr: float = 1e-3  # Adam; the M-step moves each model by posterior x its fit
    model_batch: int = 32
    holdout: float = 0.3  # share of a task's windows held out to score the fitted components
    fit_epochs: int = 2  # epochs of the E-step fit of each candidate component
    fit_clusters: int = 1  # existing clusters fitted per task (highest posterior as they are)
    replay_windows: int = 2048  # a cluster's own windows kept (the newest) to anchor its fits
    replay_batch: int = 32  # own windows added to each of a cluster model's minibatches
    test_windows: int = 32  # windows per test task for test-time cluster inference


def register_method_schemas(cs) -> None:
    cs.store(group="method", name="method_schema", node=MethodConfig)
    cs.store(group="method", name="distill_method_schema", node=DistillMethodConfig)
    cs.store(group="method", name="crlunsup_schema", node=CRLUnsupConfig)
    cs.store(group="method", name="cdkd_schema", node=CDKDConfig)
    cs.store(group="method", name="llirl_schema", node=LLIRLConfig)
