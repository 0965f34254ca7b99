"""Train one continual-learning run (or a sweep with -m).

    python launch/train.py env=navigation_type2 method=dacorl protocol=quick seed=1
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from dacorl.config import ConfigError, register_configs, validate
from dacorl.runner import EXIT_INTERRUPTED, Interrupted, run

register_configs()
CONF = str(Path(__file__).resolve().parent.parent / "conf")


#: what Hydra writes into a job's directory before the job runs
HYDRA_WRITES = {".hydra", "train.log"}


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
