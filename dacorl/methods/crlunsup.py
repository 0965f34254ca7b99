"""CRL-Unsup (Lomonaco et al. 2020): reward-based shift detection + EWC consolidation (SPEC 4).

After each update the batch's mean episode return is pushed into a long (50) and a short (6)
window; ``diff = mean(short) - mean(long)``. A drop of ``diff`` below ``threshold`` is a
detected shift (once per excursion below the threshold, and never within ``cooldown`` updates
of the previous one). On a shift the method consolidates: a diagonal Fisher is estimated at the
current parameters from a fresh batch and stored with those parameters; from then on
``lambda_ewc * sum_i sum_j F_ij (theta_j - theta*_ij)^2`` over all stored pairs joins the loss.

The fresh batch is the next training rollout: the runner collects it with exactly the
parameters the detection saw, so no extra episodes are spent (the paper's Table VIII counts no
detection samples for CRL-Unsup) and the runner needs no hook.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import torch

from dacorl.algos import make_algo
from dacorl.methods.base import Method
from dacorl.policy import MultiHeadPolicy
from dacorl.rollout import Rollout

Pair = tuple[list[torch.Tensor], list[torch.Tensor]]  # (Fisher, anchor parameters)


class RewardShiftDetector:
    """Short-minus-long moving average of training returns; fires once per drop."""

    def __init__(self, long_window: int, short_window: int, threshold: float, cooldown: int):
        if not 1 <= short_window <= long_window:
            raise ValueError("need 1 <= short_window <= long_window "
                             f"(got {short_window}, {long_window})")
        self.long: deque[float] = deque(maxlen=long_window)
        self.short: deque[float] = deque(maxlen=short_window)
        self.threshold = float(threshold)
        self.cooldown = int(cooldown)
        self.diff = float("nan")
        self._armed = True
        self._since = cooldown  # updates since the last detection (none yet: not cooling)

    def push(self, value: float) -> bool:
        """Add one batch's mean return; True iff this push is a detected shift."""
        self.long.append(float(value))
        self.short.append(float(value))
        self._since += 1
        if len(self.long) < self.long.maxlen:  # a part-filled long window is no baseline yet
            return False
        self.diff = float(np.mean(self.short) - np.mean(self.long))
        if self.diff >= self.threshold:
            self._armed = True  # back above: the next drop is a new shift
            return False
        if not self._armed or self._since < self.cooldown:
            return False
        self._armed = False
        self._since = 0
        return True


def ewc_penalty(params: list[torch.Tensor], pairs: list[Pair], lam: float) -> torch.Tensor:
    """lambda * sum over stored (F, theta*) of sum_j F_j (theta_j - theta*_j)^2."""
    total = params[0].new_zeros(())
    for fisher, anchor in pairs:
        for p, f, a in zip(params, fisher, anchor, strict=True):
            total = total + (f * (p - a).pow(2)).sum()
    return lam * total


def diagonal_fisher(policy: MultiHeadPolicy, rollout: Rollout, gamma: float,
                    head: int = 0) -> list[torch.Tensor]:
    """Mean over episodes of the squared gradient of that episode's policy loss.

    The policy loss is REINFORCE's ``-mean_t log pi(a_t|s_t) G_t`` (discounted return-to-go).
    Squaring per-episode gradients rather than the batch gradient keeps the estimate from
    vanishing at a converged policy, where the mean gradient is ~0 but single episodes are not.
    """
    params = list(policy.parameters())
    fisher = [torch.zeros_like(p) for p in params]
    returns = rollout.discounted_returns(gamma)
    n = 0
    for b in range(rollout.mask.shape[1]):
        m = rollout.mask[:, b]
        if not m.any():
            continue
        obs = torch.from_numpy(rollout.obs[m, b].astype(np.float32))
        act = torch.from_numpy(rollout.actions[m, b].astype(np.float32))
        g = torch.from_numpy(returns[m, b].astype(np.float32))
        loss = -(policy.log_prob(obs, act, head) * g).mean()
        grads = torch.autograd.grad(loss, params, allow_unused=True)
        for f, gr in zip(fisher, grads, strict=True):
            if gr is not None:
                f += gr.pow(2)
        n += 1
    return [f / max(n, 1) for f in fisher]


def family_value(table, family: str, override, key: str):
    """``override`` when set, else ``table[family]``; a clear error for an unknown family."""
    if override is not None:
        return override
    if family not in table:
        raise ValueError(f"method.{key} has no default for env.family={family!r} (defaults: "
                         f"{', '.join(table)}); set method.{key} or add the family")
    return table[family]


class CRLUnsupEWC(Method):
    uses_features = False  # change detection on rewards: no random exploration

    def __init__(self, cfg, obs_dim: int, act_dim: int, rng: np.random.Generator):
        super().__init__()
        m = cfg.method
        self.name = m.name
        self.cfg = cfg
        fam = cfg.env.family
        by_family = m.per_family
        self.threshold = float(family_value({k: v.threshold for k, v in by_family.items()},
                                            fam, m.threshold, "threshold"))
        self.lambda_ewc = float(family_value({k: v.lambda_ewc for k, v in by_family.items()},
                                             fam, m.lambda_ewc, "lambda_ewc"))
        self.detector = RewardShiftDetector(m.long_window, m.short_window, self.threshold,
                                            m.cooldown)
        self.policy = MultiHeadPolicy(obs_dim, act_dim, hidden=cfg.algo.hidden)
        self.algo = make_algo(cfg.algo, self.policy)
        self.pairs: list[Pair] = []
        self.detected_shifts: list[int] = []  # global iterations of the detections
        self.segment = 0
        self._pending = False
        self._updates = 0  # == the runner's global iteration (one update per iteration)

    @property
    def num_contexts(self) -> int:
        return self.segment + 1  # detected segments

    def start_period(self, period, exploration, label):
        self.assignments.append(self.segment)
        return self.segment

    def act(self, obs, rng):
        return self.policy.act_numpy(obs, 0, rng)

    def update(self, rollout):
        if self._pending:  # this batch was collected at the parameters the detection saw
            self._consolidate(rollout)
        extra = self._ewc_loss if self.pairs else None
        losses = self.algo.update(rollout, 0, extra)
        self._updates += 1
        fired = self.detector.push(float(rollout.episode_returns.mean()))
        if np.isfinite(self.detector.diff):
            losses["reward_diff"] = self.detector.diff
        if fired:
            self.segment += 1
            # Detections lag the change they see: this period is where the new segment begins.
            self.assignments[-1] = self.segment
            self.detected_shifts.append(self._updates)
            self._pending = True
            self.events.append(("shift", f"reward shift detected: diff {self.detector.diff:.3f} "
                                f"< threshold {self.threshold:g}; segment {self.segment}, "
                                f"consolidation {len(self.pairs) + 1} on the next batch"))
        return losses

    def _consolidate(self, rollout: Rollout) -> None:
        fisher = diagonal_fisher(self.policy, rollout, self.cfg.algo.gamma)
        anchor = [p.detach().clone() for p in self.policy.parameters()]
        self.pairs.append((fisher, anchor))
        self._pending = False

    def _ewc_loss(self, obs: torch.Tensor):
        pen = ewc_penalty(list(self.policy.parameters()), self.pairs, self.lambda_ewc)
        return pen, {"loss_ewc": pen.item()}

    def select(self, exploration, labels):
        return np.zeros(len(labels), dtype=int)

    def act_selected(self, obs, keys, rng, deterministic):
        return self.policy.act_numpy(obs, 0, rng, deterministic)

    def context_state(self):
        return {"num_contexts": self.num_contexts, "consolidations": len(self.pairs)}

    def summary_extra(self):
        return {"detected_shifts": list(self.detected_shifts),
                "consolidations": len(self.pairs),
                "crlunsup": {"threshold": self.threshold, "lambda_ewc": self.lambda_ewc,
                             "long_window": self.detector.long.maxlen,
                             "short_window": self.detector.short.maxlen,
                             "cooldown": self.detector.cooldown}}


def build_crlunsup_ewc(cfg, obs_dim, act_dim, rng):
    return CRLUnsupEWC(cfg, obs_dim, act_dim, rng)
