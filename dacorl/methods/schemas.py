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
    distill_current_head: bool = True
    distill_states: int = 256


def register_method_schemas(cs) -> None:
    cs.store(group="method", name="method_schema", node=MethodConfig)
    cs.store(group="method", name="distill_method_schema", node=DistillMethodConfig)
