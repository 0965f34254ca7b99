"""Methods built on the (expandable) multi-head policy: DaCoRL, Oracle and Naive.

They differ only in where context labels come from (the CRP detector, the true labels, or a
single context) and in whether distillation guards the old heads (SPEC 2.3-2.5, 4).
"""

from __future__ import annotations

import copy

import numpy as np
import torch

from dacorl.algos import make_algo
from dacorl.context import CRPContextDetector, OracleContexts, SingleContext
from dacorl.methods.base import Method
from dacorl.policy import MultiHeadPolicy, gaussian_kl


class MultiHeadMethod(Method):
    def __init__(self, cfg, obs_dim: int, act_dim: int, contexts, *, expandable: bool,
                 distill: bool, rng: np.random.Generator):
        super().__init__()
        self.name = cfg.method.name
        self.cfg = cfg
        self.contexts = contexts
        self.expandable = expandable
        self.distill = distill
        self.rng = rng  # for head choice and distillation subsamples
        self.uses_features = not isinstance(contexts, SingleContext)
        self.policy = MultiHeadPolicy(obs_dim, act_dim, hidden=cfg.algo.hidden)
        self.algo = make_algo(cfg.algo, self.policy)
        self.teacher: MultiHeadPolicy | None = None
        self.head = 0

    @property
    def num_contexts(self) -> int:
        return self.contexts.num_contexts

    # ---- periods ---------------------------------------------------------------------------
    def start_period(self, period, exploration, label):
        feature = None if exploration is None else exploration.features[0]
        if isinstance(self.contexts, OracleContexts):
            z = self.contexts.assign(feature, label)
        else:
            z = self.contexts.assign(feature)
        if self.expandable and z >= self.policy.num_heads:
            self._add_head()
        self.head = z if self.expandable else 0
        self.assignments.append(int(z))
        # The first task trains from scratch (Alg. 1 line 6); afterwards the network as it
        # stands at the period start, expansion included, is the teacher.
        if self.distill and period > 0:
            self.teacher = copy.deepcopy(self.policy).requires_grad_(False)
            self.teacher.refresh_numpy_views()
        return int(z)

    def _add_head(self) -> None:
        strategy = self.cfg.head_init.name
        existing = self.policy.num_heads
        if strategy == "random":
            source = None
        elif strategy == "random_head":
            source = int(self.rng.integers(existing))
        else:  # nearest_head: the head whose context centroid is nearest to the new one's
            cents = self.contexts.centroids
            d = ((cents[:existing] - cents[existing]) ** 2).sum(axis=1)
            source = int(np.argmin(d))
        self.policy.add_head(copy_from=source)
        self.algo.add_params(self.policy.heads[-1].parameters())

    # ---- training --------------------------------------------------------------------------
    def act(self, obs, rng):
        return self.policy.act_numpy(obs, self.head, rng)

    def update(self, rollout):
        extra = self._distill_loss if self.teacher is not None else None
        return self.algo.update(rollout, self.head, extra)

    def _distill_loss(self, obs: torch.Tensor):
        """lambda * sum_k E_s KL(pi_k(.|s) || pi_k^teacher(.|s)) over this period's states."""
        m = self.cfg.method
        n = int(m.distill_states)
        if 0 < n < len(obs):  # an unbiased subsample of E_s keeps K heads affordable
            obs = obs[torch.from_numpy(self.rng.choice(len(obs), n, replace=False))]
        heads = [k for k in range(self.policy.num_heads)
                 if k != self.head or m.distill_current_head]
        if not heads:
            return obs.new_zeros(()), {"loss_distill": 0.0}
        mean, log_std = self.policy.heads_forward(self.policy.features(obs), heads)
        with torch.no_grad():
            t_mean, t_log_std = self.teacher.heads_forward(self.teacher.features(obs), heads)
        # KL per head and state (H, N); mean over states, sum over heads (Eqs. 12-13)
        kl = gaussian_kl(mean, log_std.unsqueeze(1), t_mean, t_log_std.unsqueeze(1))
        total = kl.mean(dim=1).sum()
        return m.kd_lambda * total, {"loss_distill": total.item()}

    # ---- testing ---------------------------------------------------------------------------
    def select(self, exploration, labels):
        if not self.expandable:
            return np.zeros(len(labels), dtype=int)
        features = exploration.features
        if isinstance(self.contexts, OracleContexts):
            pairs = zip(features, labels, strict=True)
            return np.array([self.contexts.infer(x, y) for x, y in pairs])
        return np.array([self.contexts.infer(x) for x in features])

    def act_selected(self, obs, keys, rng, deterministic):
        return self.policy.act_numpy(obs, keys, rng, deterministic)

    def context_state(self):
        c = self.contexts
        return {"num_contexts": c.num_contexts,
                "posterior": np.asarray(c.last_posterior).tolist(),
                "counts": c.counts.tolist(),
                "centroids": c.centroids.tolist()}


def build_dacorl(cfg, obs_dim, act_dim, rng):
    det = CRPContextDetector(cfg.context.alpha, cfg.context.sigma)
    return MultiHeadMethod(cfg, obs_dim, act_dim, det, expandable=True, distill=True, rng=rng)


def build_oracle(cfg, obs_dim, act_dim, rng):
    return MultiHeadMethod(cfg, obs_dim, act_dim, OracleContexts(), expandable=True,
                           distill=True, rng=rng)


def build_naive(cfg, obs_dim, act_dim, rng):
    return MultiHeadMethod(cfg, obs_dim, act_dim, SingleContext(), expandable=False,
                           distill=False, rng=rng)
