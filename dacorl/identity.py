"""A run's identity: the resolved config that defines what it computes, kept in its directory.

``run_identity.json`` is written when a run starts afresh: its config and the commit it
started from. ``resume=true`` (or a SLURM requeue) with a config that differs from it is
refused before any work, naming the keys, so an interrupted run is never continued as another
experiment and labelled as either; so is a resume from another commit, so a run is one code
version from its first period to its last (its summary names the commit that finished it).
"""

from __future__ import annotations

import json
from pathlib import Path

from omegaconf import OmegaConf

from dacorl.config import ConfigError
from dacorl.files import write_atomic
from dacorl.provenance import git_info

IDENTITY = "run_identity.json"
#: keys that change how a run is watched or started, not what it computes
VOLATILE = ("progress", "tracking", "resume")
#: keys added to the config after runs were recorded without them, with the value that computes
#: what those runs computed: a record without the key matches this value (and only this one),
#: so a run begun at an older commit resumes unless the option is actually changed
ADDED_KEYS: dict[str, object] = {
    "context.features": "mean",
    "algo.baseline": "none",  # REINFORCE's, since e1fcef6 (PPO has none: absent on both sides)
    "algo.baseline_ridge": 1e-5,
}


def experiment_config(cfg) -> dict:
    """The resolved config minus the volatile keys, as plain data."""
    data = OmegaConf.to_container(cfg, resolve=True)
    return {k: v for k, v in data.items() if k not in VOLATILE and k != "hydra"}


def _flat(d, prefix: str = "") -> dict[str, object]:
    if not isinstance(d, dict):
        return {prefix[:-1]: d}
    out: dict[str, object] = {}
    for k, v in d.items():
        out.update(_flat(v, f"{prefix}{k}."))
    return out


def differences(recorded: dict, current: dict) -> list[str]:
    """``key: recorded -> current`` for every dotted key whose value differs."""
    a, b = _flat(recorded), _flat(current)
    for d in (a, b):
        d.update({k: v for k, v in ADDED_KEYS.items() if k not in d})
    return [
        f"{k}: {a.get(k, '(absent)')!r} -> {b.get(k, '(absent)')!r}"
        for k in sorted(set(a) | set(b))
        if a.get(k, "(absent)") != b.get(k, "(absent)")
    ]


def write_identity(out_dir: Path, cfg) -> None:
    write_atomic(
        Path(out_dir) / IDENTITY,
        json.dumps({"config": experiment_config(cfg), "git": git_info()}, indent=1, sort_keys=True),
    )


def check_commit(out_dir: Path) -> None:
    """Raise ConfigError if the unfinished run in ``out_dir`` began at a commit other than this
    checkout's (a record without one, or an unknown commit on either side: nothing to
    compare). A finished run is never continued, so it is not checked."""
    try:
        record = json.loads((Path(out_dir) / IDENTITY).read_text())
    except (OSError, ValueError):
        return  # none, or unreadable: check_identity has said so already
    began = str((record.get("git") or {}).get("commit", "unknown"))
    now = git_info()["commit"]
    if "unknown" not in (began, now) and began != now:
        raise ConfigError(
            f"resume=true at commit {now[:7]}, but the run in {out_dir} began at commit "
            f"{began[:7]}: resume it from a checkout of {began[:7]} (a git worktree), so the "
            "whole run is one code version, or choose another hydra.run.dir"
        )


def check_identity(out_dir: Path, cfg) -> None:
    """Raise ConfigError if ``out_dir`` records a run of another config (no record: nothing
    to compare, as for runs begun before identities were kept)."""
    path = Path(out_dir) / IDENTITY
    if not path.exists():
        return
    try:
        recorded = json.loads(path.read_text())["config"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ConfigError(
            f"{path} is unreadable ({e}); cannot tell which run this directory "
            "holds: choose another hydra.run.dir"
        ) from None
    diff = differences(recorded, experiment_config(cfg))
    if diff:
        shown = "; ".join(diff[:6]) + (f"; and {len(diff) - 6} more" if len(diff) > 6 else "")
        raise ConfigError(
            f"resume=true with a config that differs from the run in {out_dir} "
            f"({shown}): resume with the run's values, or choose another "
            "hydra.run.dir"
        )
