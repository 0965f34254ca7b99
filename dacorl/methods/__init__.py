"""Continual-learning methods, by config name (``method=<name>``)."""

from __future__ import annotations

from dacorl.methods.base import Method
from dacorl.methods.cdkd import build_cdkd
from dacorl.methods.crlunsup import build_crlunsup_ewc
from dacorl.methods.llirl import build_llirl
from dacorl.methods.multihead import build_dacorl, build_naive, build_oracle

BUILDERS = {"dacorl": build_dacorl, "oracle": build_oracle, "naive": build_naive,
            "crlunsup_ewc": build_crlunsup_ewc, "cdkd": build_cdkd, "llirl": build_llirl}


def make_method(cfg, obs_dim: int, act_dim: int, rng) -> Method:
    name = cfg.method.name
    if name not in BUILDERS:
        raise ValueError(f"method must be one of: {', '.join(BUILDERS)} (got {name!r})")
    return BUILDERS[name](cfg, obs_dim, act_dim, rng)


__all__ = ["BUILDERS", "Method", "make_method"]
