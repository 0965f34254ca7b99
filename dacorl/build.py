"""Building a run from its config: the one place that turns the ``env`` and ``tasks`` keys into
a task family and its sequence, and ``method`` into a method on its own random stream.

The runner, the CDKD and LLIRL replays, the analysis (detection, figures) and the benchmarks
all call :func:`build_setup`, so they all face the very tasks a run faces.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from omegaconf import OmegaConf

from dacorl import streams
from dacorl.envs import make_family
from dacorl.envs.base import TaskFamily
from dacorl.tasks import TaskSequence, sequence_from_config


@dataclass(frozen=True)
class RunSetup:
    family: TaskFamily
    tasks: TaskSequence


def build_setup(cfg) -> RunSetup:
    """The family of ``cfg.env`` and the sequence of ``cfg.tasks`` (a config or a plain dict
    with those two keys)."""
    if isinstance(cfg, Mapping) and not OmegaConf.is_config(cfg):
        cfg = OmegaConf.create({"env": dict(cfg["env"]), "tasks": dict(cfg["tasks"])})
    family = make_family(cfg.env)
    return RunSetup(family, sequence_from_config(family, cfg.tasks))


def build_method(cfg, setup: RunSetup):
    """The method of ``cfg.method`` for this family, on the learning stream ``method``."""
    from dacorl.methods import make_method  # torch: only when a method is built

    return make_method(
        cfg, setup.family.obs_dim, setup.family.act_dim, streams.learning(cfg.seed, "method")
    )
