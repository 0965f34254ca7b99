"""A method as a composition: a context model x a head layout x forgetting guards.

Per period: the guards see the task end (``before_period``); the context model labels the new
task; the layout picks (or adds) the head for that label; the guards see the new head (the
distillation snapshot). Per update: the guards see the batch, the layout trains on it with
the guards' loss terms added, and the context model may detect a shift inside the task, which
the guards then see. Nothing here is specific to one paper method (``registry.METHODS``
lists the compositions; :mod:`dacorl.methods.build` assembles them from the config).
"""

from __future__ import annotations

import numpy as np
import torch

from dacorl.methods.base import Method
from dacorl.methods.contexts import ContextModel
from dacorl.methods.guards import Guard, LossFn
from dacorl.state import set_generator, to_plain


def merge(into: dict, extra: dict) -> dict:
    """Nested dicts merged key by key (two pieces may report into one summary section)."""
    for k, v in extra.items():
        if isinstance(v, dict) and isinstance(into.get(k), dict):
            merge(into[k], v)
        else:
            into[k] = v
    return into


class ComposedMethod(Method):
    def __init__(
        self,
        name: str,
        contexts: ContextModel,
        layout,
        guards: list[Guard],
        *,
        rng: np.random.Generator,
    ):
        super().__init__()
        self.name = name
        self.rng = rng  # the method's stream, shared by its pieces (restored in place)
        self.contexts, self.layout, self.guards = contexts, layout, list(guards)
        self.uses_features = contexts.uses_features
        self._updates = 0  # == the runner's global iteration (one update per iteration)

    @property
    def num_contexts(self) -> int:
        return self.contexts.num_contexts

    def guard(self, name: str) -> Guard:
        """The guard of that registry name (KeyError if the method has none)."""
        for g in self.guards:
            if g.name == name:
                return g
        raise KeyError(f"{self.name} has no {name!r} guard")

    def _drain(self) -> None:
        self.events.extend(self.contexts.events)
        self.contexts.events.clear()

    # ---- periods and updates ---------------------------------------------------------------
    def start_period(self, period, exploration, label):
        for g in self.guards:
            g.before_period(self.layout, period)
        z = int(self.contexts.assign(exploration, label))
        self.layout.start_period(z, self.contexts)
        self.assignments.append(z)
        for g in self.guards:
            g.start_period(self.layout, period)
        self._drain()
        return z

    def act(self, obs, rng):
        return self.layout.act(obs, rng)

    def update(self, rollout):
        self._updates += 1
        for g in self.guards:
            g.before_update(self.layout, rollout, self._updates)
        losses = self.layout.update(rollout, self._extra_loss())
        shift = self.contexts.after_update(rollout, losses, self._updates)
        if shift is not None:
            self.assignments[-1] = shift.segment
            texts = [shift.text, *(g.on_shift(self.layout, shift.onset) for g in self.guards)]
            self.events.append(("shift", "; ".join(t for t in texts if t)))
        self._drain()
        return losses

    def _extra_loss(self) -> LossFn | None:
        fns = [f for f in (g.loss_fn(self.layout) for g in self.guards) if f is not None]
        if len(fns) <= 1:  # one term is passed as it is: no "+ 0" in the loss
            return fns[0] if fns else None

        def total(obs: torch.Tensor):
            loss, logs = fns[0](obs)
            for f in fns[1:]:
                more, more_logs = f(obs)
                loss, logs = loss + more, {**logs, **more_logs}
            return loss, logs

        return total

    # ---- testing ---------------------------------------------------------------------------
    def select(self, exploration, labels):
        if self.layout.single:
            return np.zeros(len(labels), dtype=int)
        return self.contexts.select(exploration, labels)

    def act_selected(self, obs, keys, rng, deterministic):
        return self.layout.act_selected(obs, keys, rng, deterministic)

    def context_state(self):
        state = self.contexts.context_state()
        for g in self.guards:
            state.update(g.context_state())
        return state

    # ---- checkpoints: plain data (dacorl.state) --------------------------------------------
    def state_dict(self) -> dict:
        return {
            "rng": to_plain(self.rng),
            "updates": self._updates,
            "assignments": list(self.assignments),
            "events": list(self.events),
            "contexts": self.contexts.state_dict(),
            "layout": self.layout.state_dict(),
            "guards": {g.name: g.state_dict() for g in self.guards},
        }

    def load_state_dict(self, state: dict) -> None:
        """Continue from ``state`` in this freshly built method (same config)."""
        if set(state["guards"]) != {g.name for g in self.guards}:
            raise ValueError(
                f"the saved state has guards {sorted(state['guards'])}, this "
                f"method {[g.name for g in self.guards]}"
            )
        set_generator(self.rng, state["rng"])
        self._updates = int(state["updates"])
        self.assignments = [int(a) for a in state["assignments"]]
        self.events = [tuple(e) for e in state["events"]]
        self.contexts.load_state_dict(state["contexts"])
        self.layout.load_state_dict(state["layout"])
        for g in self.guards:
            g.load_state_dict(state["guards"][g.name], self.layout)

    def summary_extra(self):
        out = self.contexts.summary_extra()
        for g in self.guards:
            merge(out, g.summary_extra())
        return out
