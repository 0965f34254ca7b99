"""Typed schemas of the ``method`` config options (``conf/method/*.yaml`` start from these)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from omegaconf import MISSING


@dataclass
class Assumes:
    task_labels: bool = False  # the method is told each task's context label (Oracle)
    num_contexts: bool = False  # the method is told the number of contexts in advance (CDKD)


@dataclass
class EWCFamilyDefaults:
    """One env family's CRL-Unsup values, chosen blind on tasks.seed=1 (docs/crlunsup.md).

    threshold: -5 x 1.4826 x MAD of ``diff`` in a lambda_ewc=0 run (2 significant figures);
    lambda_ewc: the best R_bar_ave over a factor-10 grid, with that threshold.
    """

    threshold: float = MISSING  # diff = mean(short) - mean(long) below this is a shift
    lambda_ewc: float = MISSING  # weight of sum_k F_k (theta - theta*_k)^2


@dataclass
class MethodConfig:
    """Every method: its name, what it is told, its composition (dacorl.registry) and the
    keys of the forgetting guards, so any method can take either guard (an ablation)."""

    name: str = MISSING
    assumes: Assumes = field(default_factory=Assumes)
    context_model: str = MISSING  # registry.CONTEXT_MODELS
    heads: str = MISSING  # registry.HEAD_LAYOUTS
    guards: list[str] = field(default_factory=list)  # registry.GUARDS
    # the distillation guard (Eq. 13)
    kd_lambda: float = 0.001  # conf/experiment/select_kd_lambda.yaml
    distill_current_head: bool = True  # Eq. 13 sums over every head, the trained one included
    distill_states: int = 256
    # the EWC guard
    lambda_ewc: float | None = None  # null: per_family[env.family].lambda_ewc
    ewc_trigger: str = "period"  # consolidate at each task boundary, or at a detected shift
    # Chosen blind on tasks.seed=1 for CRL-Unsup by the rules of docs/crlunsup.md
    # (conf/method/crlunsup_ewc.yaml carries the same values, with the measurements):
    # threshold of the reward-shift detector, lambda_ewc of the EWC guard.
    per_family: dict[str, EWCFamilyDefaults] = field(
        default_factory=lambda: {
            "navigation": EWCFamilyDefaults(threshold=-4.2, lambda_ewc=0.001),
            "locomotion": EWCFamilyDefaults(threshold=-59.0, lambda_ewc=0.01),
        }
    )


@dataclass
class CRLUnsupConfig(MethodConfig):
    """The reward-shift context model's keys (the EWC guard's are in MethodConfig)."""

    long_window: int = 50
    short_window: int = 6
    cooldown: int = 50  # updates after a detection during which no other one can fire
    threshold: float | None = None  # null: per_family[env.family].threshold


@dataclass
class CDKDConfig(MethodConfig):
    # K: "auto" = the number of contexts DaCoRL's detector forms on the same sequence with the
    # same settings and exploration streams (paper l.485); an integer >= 1 fixes K.
    num_contexts: Any = "auto"


#: LLIRL's likelihood variants and model targets (docs/llirl.md)
LLIRL_VARIANTS = ("original", "product")
LLIRL_TARGETS = ("reward", "next_state", "both")


@dataclass
class LLIRLConfig(MethodConfig):
    variant: str = "product"  # product (default) or original (SPEC 4 literally); docs/llirl.md
    window: int = 4  # H consecutive (raw state, action) pairs per model input
    window_stride: int = 1  # a window starts every this many steps (LLIRL: every step)
    target: str | None = None  # reward | next_state | both; null: targets[env.name/family]
    targets: dict[str, str] = field(default_factory=dict)
    model_hidden: int = 200
    sigma: float = 0.25  # std of the Gaussian residual likelihood
    concentration: float = 1.0  # CRP concentration
    model_lr: float = 1e-3  # Adam; the M-step runs at model_lr x posterior
    model_batch: int = 32
    init_epochs: int = 10  # nominal training of the first task's model (and the shared one)
    shared_pool: int = 8192  # reservoir of seen windows the shared initial model trains on


def register_method_schemas(cs) -> None:
    cs.store(group="schema/method", name="method", node=MethodConfig)
    cs.store(group="schema/method", name="crlunsup", node=CRLUnsupConfig)
    cs.store(group="schema/method", name="cdkd", node=CDKDConfig)
    cs.store(group="schema/method", name="llirl", node=LLIRLConfig)
