"""The overrides of a run made through :func:`dacorl.runner.run` directly, without
``launch/train.py`` (which writes Hydra's ``.hydra/overrides.yaml``): what the run's config
changes from the config its group choices compose to, as Hydra overrides.

The analysis places a run in a table cell from its config, and keeps out of the cell any run
whose overrides change what it computes (``analysis/departures.py``). Without a record of the
overrides, a run whose config was edited in Python (``cfg.algo.lr = 0.01``) would pass for its
cell's experiment; this module gives it the record a command line would have given. It is
computed at the run's own commit, where the defaults are the ones the run departed from.
"""

from __future__ import annotations

import logging
from typing import Any

import yaml
from omegaconf import DictConfig, OmegaConf

from dacorl.config import compose_config

log = logging.getLogger("dacorl")

#: the config groups whose option a run's ``<group>.name`` names (conf/<group>/<name>.yaml);
#: ``algo`` too, which the env's option chooses unless the command line does
GROUPS = ("env", "method", "head_init", "protocol")


def _leaves(node: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(node, dict) and node:
        out: dict[str, Any] = {}
        for k, v in node.items():
            out.update(_leaves(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: node}


def _value(v: Any) -> str:
    return yaml.safe_dump(v, default_flow_style=True, width=10**6).strip().removesuffix("\n...")


def inferred_overrides(cfg: DictConfig) -> list[str] | None:
    """``cfg`` as overrides of the main config: its group choices (``env=navigation_type2``,
    named by each group's ``name``; ``algo=ppo`` only where it is not the env's own), then
    every leaf whose value differs from what those
    choices compose to (``algo.lr=0.01``; ``+key=value`` for a key the composed config lacks,
    ``~key`` for one ``cfg`` dropped). None, with a log line, when that cannot be known: a
    ``name`` that is no option file (``method.name=oracle_networks``), or Hydra initialised
    already."""
    choices = [f"{g}={OmegaConf.select(cfg, f'{g}.name')}" for g in GROUPS]
    try:
        base = compose_config(choices)
        if base.algo.name != cfg.algo.name:
            choices.insert(1, f"algo={cfg.algo.name}")
            base = compose_config(choices)
    except Exception as e:  # any failure to compose means "unknown", said once
        log.info(
            "this run's overrides are not recorded (its config composes from no choices "
            "of conf/: %s)",
            str(e).splitlines()[0] if str(e) else type(e).__name__,
        )
        return None
    mine = _leaves(OmegaConf.to_container(cfg, resolve=True))
    theirs = _leaves(OmegaConf.to_container(base, resolve=True))
    out = list(choices)
    for key in sorted(mine.keys() | theirs.keys()):
        if key not in theirs:
            out.append(f"+{key}={_value(mine[key])}")
        elif key not in mine:
            out.append(f"~{key}")
        elif mine[key] != theirs[key]:
            out.append(f"{key}={_value(mine[key])}")
    return out
