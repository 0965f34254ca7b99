"""Forgetting guards: each adds one loss term to the base algorithm's and owns its parameters.

A guard sees the method's head layout (its ``policy``, the trained ``head``) at four points:
``before_period`` (a task is about to begin), ``start_period`` (its context and head are
set), ``before_update`` (a batch is about to be trained on) and ``on_shift`` (the context
model detected a change inside a task). ``loss_fn`` returns the term to add to this update's
loss, or None while the guard has nothing to protect.

- :class:`Distillation` (DaCoRL, SPEC 2.4, Eq. 13): ``kd_lambda sum_k E_s KL(pi_k || pi_k^old)``
  over every head (the trained one too, unless ``current_head`` is off), against a snapshot
  of the network taken when the period starts.
- :class:`EWC` (Kirkpatrick et al.; CRL-Unsup's guard, SPEC 4): ``lambda_ewc sum_k F_k (theta -
  theta*_k)^2`` over stored pairs (Fisher, anchor), a pair per task boundary (``trigger``
  ``period``) or per detected reward shift (``shift``, CRL-Unsup: docs/crlunsup.md).

The hooks' base class is in :mod:`dacorl.methods.guard_base`, EWC in :mod:`dacorl.methods.ewc`;
every name stays importable from here.
"""

from __future__ import annotations

import copy

import numpy as np
import torch

from dacorl.methods.ewc import EWC, EWC_TRIGGERS, EWCAnchors, Pair, diagonal_fisher, ewc_penalty
from dacorl.methods.guard_base import Guard, LossFn
from dacorl.policy import MultiHeadPolicy, gaussian_kl

__all__ = [
    "EWC",
    "EWC_TRIGGERS",
    "Distillation",
    "EWCAnchors",
    "Guard",
    "LossFn",
    "Pair",
    "diagonal_fisher",
    "ewc_penalty",
]


class Distillation(Guard):
    """Eq. 13: every head's KL to the network as it stood when the period began."""

    name = "distill"

    def __init__(
        self, kd_lambda: float, *, states: int, current_head: bool, rng: np.random.Generator
    ):
        self.kd_lambda = float(kd_lambda)
        self.states = int(states)  # states per iteration in E_s (0: all); unbiased subsample
        self.current_head = bool(current_head)
        self.rng = rng  # the method's stream (subsamples)
        self.teacher: MultiHeadPolicy | None = None

    def start_period(self, layout, period):
        # The first task trains from scratch (Alg. 1 line 6); afterwards the network as it
        # stands at the period start, expansion included, is the teacher.
        if period > 0:
            self.teacher = copy.deepcopy(layout.policy).requires_grad_(False)
            self.teacher.refresh_numpy_views()

    def state_dict(self):
        return {"teacher": None if self.teacher is None else self.teacher.state_dict()}

    def load_state_dict(self, state, layout):
        self.teacher = None
        if state["teacher"] is not None:  # the snapshot has the network's shape
            self.teacher = copy.deepcopy(layout.policy).requires_grad_(False)
            self.teacher.load_state_dict(state["teacher"])
            self.teacher.refresh_numpy_views()

    def loss_fn(self, layout):
        if self.teacher is None:
            return None
        return lambda obs: self.loss(layout.policy, layout.head, obs)

    def loss(self, policy: MultiHeadPolicy, head: int, obs: torch.Tensor):
        """lambda * sum_k E_s KL(pi_k(.|s) || pi_k^teacher(.|s)) over this period's states."""
        n = self.states
        if 0 < n < len(obs):  # an unbiased subsample of E_s keeps K heads affordable
            obs = obs[torch.from_numpy(self.rng.choice(len(obs), n, replace=False))]
        heads = [k for k in range(policy.num_heads) if k != head or self.current_head]
        if not heads:
            return obs.new_zeros(()), {"loss_distill": 0.0}
        mean, log_std = policy.heads_forward(policy.features(obs), heads)
        with torch.no_grad():
            t_mean, t_log_std = self.teacher.heads_forward(self.teacher.features(obs), heads)
        # KL per head and state (H, N); mean over states, sum over heads (Eqs. 12-13)
        kl = gaussian_kl(mean, log_std.unsqueeze(1), t_mean, t_log_std.unsqueeze(1))
        total = kl.mean(dim=1).sum()
        return self.kd_lambda * total, {"loss_distill": total.item()}
