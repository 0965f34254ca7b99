"""From a config to a method: each piece is built from the keys it owns, by registry name.

``make_method`` is the only place that reads ``cfg.method``; every piece's constructor takes
plain values (e.g. :class:`~dacorl.methods.guards.Distillation` takes ``kd_lambda``). One
generator, the method's stream, is shared by the pieces in the order they draw from it.
"""

from __future__ import annotations

import numpy as np

from dacorl.context import OracleContexts, SingleContext
from dacorl.context.standardize import make_detector
from dacorl.methods.cdkd import SequentialKMeans, resolve_num_contexts
from dacorl.methods.compose import ComposedMethod
from dacorl.methods.contexts import (
    EnvModelContexts,
    FeatureContexts,
    KMeansContexts,
    RewardShiftContexts,
)
from dacorl.methods.crlunsup import RewardShiftDetector, family_value
from dacorl.methods.guards import EWC, Distillation
from dacorl.methods.layouts import SeparateNetworks, SharedHeads
from dacorl.methods.llirl import resolve_target
from dacorl.registry import CONTEXT_MODELS, GUARDS, HEAD_LAYOUTS, composition_problem


def _per_family(cfg, key: str):
    m = cfg.method
    table = {k: v[key] for k, v in m.per_family.items()}
    return float(family_value(table, cfg.env.family, m[key], key))


# ---- context models --------------------------------------------------------------------------
def _crp(cfg, act_dim, rng):
    c = cfg.context
    return FeatureContexts(make_detector(c.get("features", "mean"), c.alpha, c.sigma))


def _labels(cfg, act_dim, rng):
    return FeatureContexts(OracleContexts(), labelled=True)


def _single(cfg, act_dim, rng):
    return FeatureContexts(SingleContext())


def _kmeans(cfg, act_dim, rng):
    k, source = resolve_num_contexts(cfg)
    return KMeansContexts(SequentialKMeans(k), source)


def _reward_shift(cfg, act_dim, rng):
    m = cfg.method
    return RewardShiftContexts(
        RewardShiftDetector(
            m.long_window, m.short_window, _per_family(cfg, "threshold"), m.cooldown
        )
    )


def _env_models(cfg, act_dim, rng):
    m = cfg.method
    library = {
        "hidden": int(m.model_hidden),
        "sigma": float(m.sigma),
        "concentration": float(m.concentration),
        "lr": float(m.model_lr),
        "batch": int(m.model_batch),
        "init_epochs": int(m.init_epochs),
        "shared_pool": int(m.shared_pool),
    }
    return EnvModelContexts(
        act_dim,
        window=int(m.window),
        stride=int(m.window_stride),
        target=resolve_target(cfg),
        variant=str(m.variant),
        library_args=library,
        rng=rng,
    )


CONTEXT_BUILDERS = {
    "crp": _crp,
    "labels": _labels,
    "single": _single,
    "kmeans": _kmeans,
    "reward_shift": _reward_shift,
    "env_models": _env_models,
}


# ---- head layouts ----------------------------------------------------------------------------
def _shared(mode: str):
    def build(cfg, obs_dim, act_dim, rng, contexts):
        k = contexts.k if mode == "fixed" else 1
        return SharedHeads(
            obs_dim,
            act_dim,
            cfg.algo,
            mode=mode,
            head_init=cfg.head_init.name,
            rng=rng,
            num_heads=k,
        )

    return build


def _networks(cfg, obs_dim, act_dim, rng, contexts):
    return SeparateNetworks(obs_dim, act_dim, cfg.algo, rng=rng)


LAYOUT_BUILDERS = {
    "single": _shared("single"),
    "expandable": _shared("expandable"),
    "fixed": _shared("fixed"),
    "networks": _networks,
}


# ---- forgetting guards -----------------------------------------------------------------------
def _distill(cfg, rng):
    m = cfg.method
    return Distillation(
        m.kd_lambda, states=m.distill_states, current_head=m.distill_current_head, rng=rng
    )


def _ewc(cfg, rng):
    m = cfg.method
    trigger = str(m.ewc_trigger)
    # a shift's drop began at most short_window batches back: keep that many and one more
    history = int(m.short_window) + 1 if trigger == "shift" else 1
    paired = m.context_model == "reward_shift"  # CRL-Unsup's summary section
    return EWC(
        _per_family(cfg, "lambda_ewc"),
        trigger=trigger,
        history=history,
        summary_key="crlunsup" if paired else "ewc",
    )


GUARD_BUILDERS = {"distill": _distill, "ewc": _ewc}


def register_context_model(name: str, about: str, builder) -> None:
    """A new context model: ``builder(cfg, act_dim, rng) -> ContextModel``."""
    CONTEXT_MODELS[name] = about
    CONTEXT_BUILDERS[name] = builder


def register_layout(name: str, about: str, builder) -> None:
    """A new head layout: ``builder(cfg, obs_dim, act_dim, rng, contexts)``."""
    HEAD_LAYOUTS[name] = about
    LAYOUT_BUILDERS[name] = builder


def register_guard(name: str, about: str, builder) -> None:
    """A new forgetting guard: ``builder(cfg, rng) -> Guard``."""
    GUARDS[name] = about
    GUARD_BUILDERS[name] = builder


def make_method(cfg, obs_dim: int, act_dim: int, rng: np.random.Generator) -> ComposedMethod:
    """The method ``cfg.method`` composes; ``rng`` is its stream (``[seed, 1]``)."""
    m = cfg.method
    problem = composition_problem(m)
    if problem:
        raise ValueError(problem)
    if "ewc" in m.guards and m.heads == "networks":
        raise ValueError(
            "method.guards: ewc guards one shared network; it does not combine "
            "with method.heads=networks"
        )
    contexts = CONTEXT_BUILDERS[m.context_model](cfg, act_dim, rng)
    layout = LAYOUT_BUILDERS[m.heads](cfg, obs_dim, act_dim, rng, contexts)
    guards = [GUARD_BUILDERS[g](cfg, rng) for g in m.guards]
    return ComposedMethod(str(m.name), contexts, layout, guards, rng=rng)
