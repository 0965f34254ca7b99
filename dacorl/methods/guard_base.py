"""The hooks of a forgetting guard (:class:`Guard`) and the loss term it returns (``LossFn``).

The guards themselves are in :mod:`dacorl.methods.guards` (distillation) and
:mod:`dacorl.methods.ewc`; both names are importable from :mod:`dacorl.methods.guards`.
"""

from __future__ import annotations

from collections.abc import Callable

import torch

from dacorl.rollout import Rollout

LossFn = Callable[[torch.Tensor], tuple[torch.Tensor, dict]]


class Guard:
    """The hooks a forgetting guard may use; every one is optional."""

    name = ""

    def before_period(self, layout, period: int) -> None: ...

    def start_period(self, layout, period: int) -> None: ...

    def before_update(self, layout, rollout: Rollout, update: int) -> None: ...

    def on_shift(self, layout, onset: int) -> str:
        """A shift was detected inside the task; returns text for the run's event log."""
        return ""

    def loss_fn(self, layout) -> LossFn | None:
        return None

    def context_state(self) -> dict:
        return {}

    def summary_extra(self) -> dict:
        return {}

    def state_dict(self) -> dict:
        return {}

    def load_state_dict(self, state: dict, layout) -> None: ...
