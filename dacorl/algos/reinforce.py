"""REINFORCE (vanilla policy gradient), as configured in the paper's Table IX and LLIRL.

One call to :meth:`Reinforce.update` is one policy iteration:

1. discounted return-to-go ``G_t`` (gamma 0.95) for every step of the 16 episodes;
2. ``loss_rl = -mean_t log pi(a_t | s_t) G_t`` over all valid steps (LLIRL's weighted mean,
   no baseline);
3. plus the method's extra term (DaCoRL's distillation, CRL-Unsup's EWC), if any;
4. one SGD step (lr 0.02) after clipping the gradient norm to 1.0.

``algo.baseline=linear`` is a named variant, not the paper's: step 2 weights by
``G_t - V(s_t)``, with LLIRL's linear feature baseline (the one its PPO uses,
:mod:`dacorl.algos.baseline`) refitted on the batch first, unnormalised. It asks whether
variance reduction changes where the faithful learner gets stuck (docs/campaign.md).

Logged: ``loss_rl`` (the surrogate above), ``loss_total`` (with the extra term),
``grad_norm`` (before clipping); with the baseline, ``baseline_explained_variance``
(``1 - Var(G - V) / Var(G)`` of the fit).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from dacorl.algos.baseline import LinearFeatureBaseline, baseline_features, explained_variance
from dacorl.policy import MultiHeadPolicy
from dacorl.registry import BASELINES
from dacorl.rollout import Rollout

ExtraLoss = Callable[[torch.Tensor], tuple[torch.Tensor, dict]]


def make_optimizer(name: str, params, lr: float) -> torch.optim.Optimizer:
    if name == "sgd":
        return torch.optim.SGD(params, lr=lr)
    if name == "adam":
        return torch.optim.Adam(params, lr=lr)
    raise ValueError(f"algo.optimizer must be one of: sgd, adam (got {name!r})")


def flat_steps(rollout: Rollout) -> tuple[torch.Tensor, torch.Tensor, np.ndarray]:
    """Observations and actions of all valid steps as float32 tensors, and the step mask."""
    m = rollout.mask
    obs = torch.from_numpy(rollout.obs[m].astype(np.float32))
    act = torch.from_numpy(rollout.actions[m].astype(np.float32))
    return obs, act, m


class Reinforce:
    def __init__(self, cfg, policy: MultiHeadPolicy):
        self.cfg = cfg
        self.policy = policy
        self.opt = make_optimizer(cfg.optimizer, policy.parameters(), cfg.lr)
        # refitted on every batch before it is used, so it carries no state across iterations
        kind = getattr(cfg, "baseline", "none")
        if kind not in BASELINES:
            raise ValueError(f"algo.baseline must be one of: {', '.join(BASELINES)} (got {kind!r})")
        ridge = getattr(cfg, "baseline_ridge", 1e-5)
        self.baseline = LinearFeatureBaseline(ridge) if kind == "linear" else None

    def add_params(self, params) -> None:
        """Register parameters created after construction (a new head)."""
        self.opt.add_param_group({"params": list(params)})

    def state_dict(self) -> dict:
        return {"opt": self.opt.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.opt.load_state_dict(state["opt"])

    def update(self, rollout: Rollout, head: int, extra_loss: ExtraLoss | None = None) -> dict:
        obs, act, m = flat_steps(rollout)
        returns = rollout.discounted_returns(self.cfg.gamma)
        fit = {}
        if self.baseline is not None:
            feats = baseline_features(rollout.obs)
            self.baseline.fit(rollout.obs, returns, m, feats)
            values = self.baseline.predict(rollout.obs, feats) * m
            fit["baseline_explained_variance"] = explained_variance(returns[m], values[m])
            returns = returns - values
        weights = torch.from_numpy(returns[m].astype(np.float32))

        log_prob = self.policy.log_prob(obs, act, head)
        loss_rl = -(log_prob * weights).mean()
        loss, logs = loss_rl, {}
        if extra_loss is not None:
            extra, logs = extra_loss(obs)
            loss = loss + extra

        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        grad_norm = torch.nn.utils.clip_grad_norm_(self.policy.parameters(), self.cfg.max_grad_norm)
        self.opt.step()
        return {
            "loss_rl": loss_rl.item(),
            "loss_total": loss.item(),
            "grad_norm": grad_norm.item(),
            **fit,
            **logs,
        }
