"""Train one continual-learning run (or a sweep with -m).

python launch/train.py env=navigation_type2 method=dacorl protocol=quick seed=1
"""

from __future__ import annotations

import sys

from dacorl import signals

# A single run: from here on SIGTERM/SIGINT end it with exit 75, start-up included. Not for a
# sweep's launcher process, which must stay killable (its jobs install handlers in run()).
if not any(a in ("-m", "--multirun") or a.startswith("hydra.mode=MULTIRUN") for a in sys.argv[1:]):
    signals.install()

import shutil  # noqa: E402
from pathlib import Path  # noqa: E402

import hydra  # noqa: E402
from hydra.core.hydra_config import HydraConfig  # noqa: E402
from omegaconf import DictConfig, OmegaConf  # noqa: E402

from dacorl.config import ConfigError, register_configs, validate  # noqa: E402

register_configs()
CONF = str(Path(__file__).resolve().parent.parent / "conf")


#: what Hydra writes into a job's directory before the job runs
HYDRA_WRITES = {".hydra", "train.log"}
#: what a directory holds once a run started in it
RUN_FILES = (
    "summary.json",
    "checkpoint.pt",
    "checkpoint.prev.pt",
    "run_identity.json",
    "metrics.mcap",
)


def save_hydra_files(out_dir: Path, cfg: DictConfig) -> None:
    """Hydra's own record of the job (``.hydra/config.yaml``, ``hydra.yaml``,
    ``overrides.yaml``), written here, not by Hydra (``hydra.output_subdir: null``), and only
    into a directory that holds no run yet: a refused, failing or skipped command never
    rewrites what a run's directory says about it."""
    if any((out_dir / name).exists() for name in RUN_FILES):
        return
    hc = HydraConfig.get()
    d = out_dir / ".hydra"
    d.mkdir(parents=True, exist_ok=True)
    for name, node in (
        ("config.yaml", cfg),
        ("hydra.yaml", OmegaConf.create({"hydra": hc})),
        ("overrides.yaml", hc.overrides.task),
    ):
        (d / name).write_text(OmegaConf.to_yaml(node))


def remove_if_only_hydras(out_dir: Path) -> None:
    """Remove a refused job's directory if it holds only what Hydra just wrote into it; a
    directory that holds anything else (a finished or interrupted run) is left as it is."""
    if out_dir.is_dir() and {p.name for p in out_dir.iterdir()} <= HYDRA_WRITES:
        shutil.rmtree(out_dir, ignore_errors=True)


@hydra.main(version_base="1.3", config_path=CONF, config_name="config")
def main(cfg: DictConfig) -> float:
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    try:
        validate(cfg)  # sweeps: each job's own values (single runs were checked before start)
    except ConfigError as e:
        remove_if_only_hydras(out_dir)  # nothing half-written stays behind
        print(f"Error: {e}", file=sys.stderr)
        sys.exit(2)
    save_hydra_files(out_dir, cfg)
    # torch loads here, once the config is good: bad input is refused in about a second
    # rather than after torch's import (docs/speed.md, "Start-up")
    from dacorl.runner import EXIT_INTERRUPTED, Interrupted, run

    try:
        return run(cfg, out_dir)["R_bar_ave"]
    except Interrupted as e:
        print(f"Interrupted, resumable: {e}", file=sys.stderr)
        sys.exit(EXIT_INTERRUPTED)
    except ConfigError as e:  # e.g. the directory holds another run: leave it as it is
        print(f"Error: {e}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
