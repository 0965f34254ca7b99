"""Checks of config values that a type cannot express: ranges, names, sizes, the run directory.

:func:`validate` raises :class:`ConfigError` naming the key and the allowed values for the first
bad value, before any work. Everything here is importable from :mod:`dacorl.config` as well.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from omegaconf import DictConfig, ListConfig, OmegaConf

from dacorl.methods.schemas import LLIRL_TARGETS, LLIRL_VARIANTS
from dacorl.registry import BASELINES, ENV_FAMILIES, HEAD_INITS, SINKS, composition_problem


class ConfigError(ValueError):
    """A config value outside its allowed range; the message names the key."""


#: context.features: mean (Eq. 6, the paper's) or standardized (dacorl/context/standardize.py)
CONTEXT_FEATURES = ("mean", "standardized")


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


def _bad(key: str, allowed: str, got) -> None:
    raise ConfigError(f"{key} must be {allowed} (got {got!r})")


def _is_count(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 1


#: (dotted key, test, allowed values): the range checks, in the order they are reported; a
#: key the config does not have (e.g. algo.epochs under REINFORCE) is skipped
RANGES: tuple[tuple[str, Callable, str], ...] = (
    ("algo.gamma", lambda v: 0 < v <= 1, "in (0, 1]"),
    ("algo.hidden", lambda v: v >= 1, ">= 1"),
    ("algo.lr", lambda v: v > 0, "> 0"),
    ("algo.max_grad_norm", lambda v: v >= 0, ">= 0 (0 = no clipping)"),
    ("algo.epochs", lambda v: v >= 1, ">= 1"),
    ("algo.clip", lambda v: v > 0, "> 0"),
    ("algo.gae_lambda", lambda v: 0 <= v <= 1, "in [0, 1]"),
    ("algo.baseline", lambda v: v in BASELINES, f"one of {', '.join(BASELINES)}"),
    ("algo.baseline_ridge", lambda v: v > 0, "> 0"),
    ("tasks.min_center_distance", lambda v: v >= 0, ">= 0"),
    (
        "tasks.cluster_sizes",
        lambda v: len(v) > 0 and min(v) >= 1,
        "a non-empty list of integers >= 1",
    ),
    ("context.alpha", lambda v: v >= 0, ">= 0"),
    ("context.sigma", lambda v: v > 0, "> 0"),
    ("context.feature_episodes", lambda v: v >= 1, ">= 1"),
    ("context.features", lambda v: v in CONTEXT_FEATURES, f"one of {', '.join(CONTEXT_FEATURES)}"),
    ("method.kd_lambda", lambda v: 0 <= v <= 1, "in [0, 1]"),
    ("method.num_contexts", lambda v: v == "auto" or _is_count(v), "auto or an integer >= 1"),
    ("method.ewc_trigger", lambda v: v in ("period", "shift"), "one of period, shift"),
    ("method.distill_states", lambda v: v >= 0, ">= 0 (0 = all states)"),
    ("protocol.iterations_per_task", lambda v: v >= 1, ">= 1"),
    ("tasks.cluster_std", lambda v: v >= 0, ">= 0"),
    ("tasks.num_unseen", lambda v: v >= 0, ">= 0"),
    ("head_init.name", lambda v: v in HEAD_INITS, f"one of {', '.join(HEAD_INITS)}"),
    ("eval.episodes", lambda v: v >= 1, ">= 1"),
    ("eval.generalization_episodes", lambda v: v >= 0, ">= 0"),
    ("algo.batch_episodes", lambda v: v >= 1, ">= 1"),
    ("tracking.video.width", lambda v: 16 <= v <= 1024, "an integer in [16, 1024]"),
    ("tracking.video.height", lambda v: 16 <= v <= 1024, "an integer in [16, 1024]"),
    ("tracking.video.max_frames", lambda v: v >= 1, ">= 1"),
    ("tracking.video.jpeg_quality", lambda v: 1 <= v <= 95, "an integer in [1, 95]"),
    ("tracking.video.max_kb", lambda v: v >= 1, ">= 1 (kB per period)"),
)
#: the keys of LLIRL's environment-model context model (checked when it is composed)
ENV_MODEL_RANGES: tuple[tuple[str, Callable, str], ...] = (
    ("method.variant", lambda v: v in LLIRL_VARIANTS, f"one of {', '.join(LLIRL_VARIANTS)}"),
    (
        "method.target",
        lambda v: v is None or v in LLIRL_TARGETS,
        f"one of {', '.join(LLIRL_TARGETS)} (or null)",
    ),
    *((f"method.{k}", lambda v: v > 0, "> 0") for k in ("sigma", "concentration", "model_lr")),
    *(
        (f"method.{k}", lambda v: v >= 1, ">= 1")
        for k in ("window", "window_stride", "model_hidden", "model_batch")
    ),
)
_ABSENT = object()


def _check_ranges(cfg, ranges) -> None:
    for key, ok, allowed in ranges:
        v = OmegaConf.select(cfg, key, default=_ABSENT)
        if v is not _ABSENT and not ok(v):
            _bad(
                "head_init" if key == "head_init.name" else key,
                allowed,
                list(v) if isinstance(v, ListConfig) else v,
            )


def _check_numbers(cfg) -> None:
    experiment = {k: cfg[k] for k in cfg if k != "hydra"}  # Hydra's own node is not ours
    for key, value in _numeric_leaves(experiment):  # NaN, inf would run to "finished" nonsense
        if not math.isfinite(value):
            _bad(key, "a finite number", value)
    for key in ("seed", "tasks.seed"):
        v = OmegaConf.select(cfg, key)
        if not 0 <= v <= SEED_MAX:
            _bad(key, f"an integer in [0, {SEED_MAX}]", v)


def _check_names(cfg) -> None:
    """Names the registry knows: sinks, the env family, the method's composition."""
    sinks = list(cfg.tracking.sinks)
    if "mcap" not in sinks or any(s not in SINKS for s in sinks) or len(set(sinks)) < len(sinks):
        _bad(
            "tracking.sinks",
            f"a list of {', '.join(SINKS)} without repeats, mcap included (the canonical record)",
            sinks,
        )
    if cfg.env.family not in ENV_FAMILIES:
        _bad("env.family", f"one of {', '.join(ENV_FAMILIES)}", cfg.env.family)
    m = cfg.method
    problem = composition_problem(m)
    if problem:
        raise ConfigError(problem)
    if m.ewc_trigger == "shift" and "ewc" in m.guards and m.context_model != "reward_shift":
        _bad(
            "method.ewc_trigger",
            "period unless method.context_model=reward_shift (only it detects shifts)",
            m.ewc_trigger,
        )
    needs = {"reward_shift": "long_window", "env_models": "variant", "kmeans": "num_contexts"}
    if m.context_model in needs and needs[m.context_model] not in m:
        raise ConfigError(
            f"method.context_model={m.context_model} needs its keys (e.g. "
            f"method.{needs[m.context_model]}): start from the method that uses "
            "it (method=crlunsup_ewc, llirl or cdkd) and rename it"
        )
    if m.context_model == "env_models":
        _check_ranges(cfg, ENV_MODEL_RANGES)


def _check_sizes(cfg) -> None:
    p, t = cfg.protocol, cfg.tasks
    if p.eval_every < 1 or p.iterations_per_task % p.eval_every:
        _bad(
            "protocol.eval_every",
            f"a divisor of protocol.iterations_per_task ({p.iterations_per_task})",
            p.eval_every,
        )
    total = sum(t.cluster_sizes)
    if not 1 <= t.num_tasks <= total:
        _bad("tasks.num_tasks", f"in [1, {total}] (the sum of tasks.cluster_sizes)", t.num_tasks)


def validate(cfg) -> None:
    """Raise ConfigError naming the key and the allowed values for the first bad value."""
    _check_numbers(cfg)
    _check_ranges(cfg, RANGES)
    _check_names(cfg)
    _check_sizes(cfg)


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
        raise ConfigError(
            f"hydra.run.dir / hydra.sweep.dir must be a writable location "
            f"(cannot write under {probe} for {d}: {e.strerror or e})"
        ) from None
