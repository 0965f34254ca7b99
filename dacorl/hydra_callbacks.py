"""Hydra callbacks: check the config and the output location before Hydra creates any run
directory, so bad input stops with one line and leaves nothing behind."""

from __future__ import annotations

import sys

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from dacorl.config import ConfigError, check_writable, validate


def _fail(err: Exception) -> None:
    print(f"Error: {err}", file=sys.stderr)
    sys.exit(2)


class ValidateBeforeRun(Callback):
    def on_run_start(self, config: DictConfig, **kwargs) -> None:
        try:
            validate(config)
            check_writable(config.hydra.run.dir)
        except ConfigError as e:
            _fail(e)

    def on_multirun_start(self, config: DictConfig, **kwargs) -> None:
        # Per-job values of a sweep are checked again in the job (launch/train.py).
        try:
            check_writable(config.hydra.sweep.dir)
        except ConfigError as e:
            _fail(e)
