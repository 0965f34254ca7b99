"""PPO with a clipped surrogate, as configured in the paper's Table X and LLIRL.

One call to :meth:`PPO.update` is one policy iteration on the 16 episodes of a rollout:

1. discounted returns ``G_t`` (gamma 0.95) of every step;
2. LLIRL's linear feature baseline, refitted on this batch: ridge least squares
   (ridge 1e-5) of ``G_t`` on the features ``[s, s^2, t/100, (t/100)^2, (t/100)^3, 1]``;
3. GAE advantages (lambda 1: ``A_t = G_t - V(s_t)``, no bootstrap after the last step),
   normalised to mean 0 and standard deviation 1 over all valid steps;
4. the log-probabilities of the taken actions under the policy before the update;
5. 5 epochs over the full batch (no minibatches), each one Adam step (lr 1e-3) on
   ``loss_rl + extra``, where ``loss_rl = -mean min(rho A, clip(rho, 1 - 0.2, 1 + 0.2) A)``,
   ``rho = pi(a|s) / pi_old(a|s)``, and ``extra`` is the method's term (DaCoRL's distillation,
   CRL-Unsup's EWC) recomputed on every epoch. The gradient norm is clipped to
   ``max_grad_norm`` (1.0, as LLIRL's ``learner.step(..., clip=True)``; 0 turns it off).

Logged (floats; the per-epoch ones are those of the last epoch, measured on its forward pass
before its optimiser step, as CleanRL does):

- ``loss_rl``: the clipped surrogate loss above;
- ``loss_total``: ``loss_rl`` plus the extra term;
- ``approx_kl``: the estimator ``mean((rho - 1) - log rho)`` of KL(pi_old || pi);
- ``clip_fraction``: the fraction of steps with ``|rho - 1| > clip``;
- ``entropy``: the entropy of the (state-independent) Gaussian of the trained head;
- ``grad_norm``: the global gradient norm before any clipping;
- ``baseline_explained_variance``: ``1 - Var(G - V) / Var(G)`` of the fitted baseline;
- plus whatever the extra term reports (e.g. ``loss_distill``).
"""

from __future__ import annotations

import math

import numpy as np
import torch

from dacorl.algos.baseline import LinearFeatureBaseline, baseline_features, explained_variance
from dacorl.algos.reinforce import ExtraLoss, flat_steps, make_optimizer
from dacorl.policy import MultiHeadPolicy
from dacorl.rollout import Rollout
from dacorl.state import from_plain, to_plain


def gae(
    rewards: np.ndarray, values: np.ndarray, mask: np.ndarray, gamma: float, lam: float
) -> np.ndarray:
    """Generalised advantages (H, B); the value after an episode's last step counts as 0."""
    values = values * mask
    next_values = np.zeros_like(values)
    next_values[:-1] = values[1:]
    deltas = rewards + gamma * next_values - values
    adv = np.zeros_like(rewards)
    acc = np.zeros(rewards.shape[1])
    for t in range(len(rewards) - 1, -1, -1):
        acc = deltas[t] + gamma * lam * acc
        adv[t] = acc
    return adv * mask


def clipped_surrogate(
    log_prob: torch.Tensor, old_log_prob: torch.Tensor, adv: torch.Tensor, clip: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """PPO's clipped surrogate loss (to minimise) and the log-ratio ``log rho``."""
    log_ratio = log_prob - old_log_prob
    ratio = torch.exp(log_ratio)
    unclipped = ratio * adv
    clipped = torch.clamp(ratio, 1.0 - clip, 1.0 + clip) * adv
    return -torch.min(unclipped, clipped).mean(), log_ratio


class PPO:
    def __init__(self, cfg, policy: MultiHeadPolicy):
        self.cfg = cfg
        self.policy = policy
        self.opt = make_optimizer(cfg.optimizer, policy.parameters(), cfg.lr)
        self.baseline = LinearFeatureBaseline(cfg.baseline_ridge)

    def add_params(self, params) -> None:
        """Register parameters created after construction (a new head)."""
        self.opt.add_param_group({"params": list(params)})

    def state_dict(self) -> dict:
        return {"opt": self.opt.state_dict(), "baseline": to_plain(self.baseline.weights)}

    def load_state_dict(self, state: dict) -> None:
        self.opt.load_state_dict(state["opt"])
        self.baseline.weights = from_plain(state["baseline"])

    def update(self, rollout: Rollout, head: int, extra_loss: ExtraLoss | None = None) -> dict:
        cfg = self.cfg
        obs, act, m = flat_steps(rollout)

        # 1-2. returns and the baseline refitted on this batch
        returns = rollout.discounted_returns(cfg.gamma)
        feats = baseline_features(rollout.obs)  # once, for the fit and the values
        self.baseline.fit(rollout.obs, returns, m, feats)
        values = self.baseline.predict(rollout.obs, feats) * m
        explained = explained_variance(returns[m], values[m])

        # 3. advantages, normalised over the valid steps
        adv = gae(rollout.rewards, values, m, cfg.gamma, cfg.gae_lambda)[m]
        if cfg.normalize_advantages:
            adv = (adv - adv.mean()) / (adv.std() + 1e-8)
        adv_t = torch.from_numpy(adv.astype(np.float32))

        # 4. the behaviour policy's log-probabilities
        with torch.no_grad():
            old_log_prob = self.policy.log_prob(obs, act, head)

        # 5. epochs over the full batch
        params = [p for group in self.opt.param_groups for p in group["params"]]
        for _ in range(cfg.epochs):
            log_prob = self.policy.log_prob(obs, act, head)
            loss_rl, log_ratio = clipped_surrogate(log_prob, old_log_prob, adv_t, cfg.clip)
            loss, logs = loss_rl, {}
            if extra_loss is not None:
                extra, logs = extra_loss(obs)
                loss = loss + extra

            self.opt.zero_grad(set_to_none=True)
            loss.backward()
            if cfg.max_grad_norm > 0:
                grad_norm = torch.nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
            else:
                grad_norm = torch.nn.utils.get_total_norm(
                    [p.grad for p in params if p.grad is not None]
                )
            self.opt.step()

        with torch.no_grad():  # the last epoch's statistics (its forward, before its step)
            ratio = torch.exp(log_ratio)
            approx_kl = ((ratio - 1) - log_ratio).mean()
            clip_fraction = ((ratio - 1).abs() > cfg.clip).float().mean()

        log_std = self.policy.heads[head].log_std.detach()
        entropy = float(log_std.sum() + 0.5 * len(log_std) * (1.0 + math.log(2 * math.pi)))
        return {
            "loss_rl": loss_rl.item(),
            "loss_total": loss.item(),
            "approx_kl": approx_kl.item(),
            "clip_fraction": clip_fraction.item(),
            "entropy": entropy,
            "grad_norm": grad_norm.item(),
            "baseline_explained_variance": explained,
            **logs,
        }
