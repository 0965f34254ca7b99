"""Gaussian MLP policies: the expandable multi-head network of SPEC 2.3.

``MultiHeadPolicy`` with one head that never grows is exactly the plain network of the
baselines (Linear(obs,200)+ReLU+Linear(200,200)+ReLU+Linear(200,act)), so one class serves
every method.

Acting during rollouts runs on numpy views of the torch weights (zero-copy, kept current by
the optimiser's in-place updates), which is about twice as fast as torch at batch 16 (SPEC 7.1).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

LOG_2PI = math.log(2 * math.pi)


class Head(nn.Module):
    def __init__(self, hidden: int, act_dim: int):
        super().__init__()
        self.fc = nn.Linear(hidden, hidden)
        self.out = nn.Linear(hidden, act_dim)
        self.log_std = nn.Parameter(torch.zeros(act_dim))

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        return self.out(torch.relu(self.fc(h)))


class MultiHeadPolicy(nn.Module):
    def __init__(self, obs_dim: int, act_dim: int, hidden: int = 200, num_heads: int = 1):
        super().__init__()
        self.obs_dim, self.act_dim, self.hidden = obs_dim, act_dim, hidden
        self.trunk = nn.Linear(obs_dim, hidden)
        self.heads = nn.ModuleList(Head(hidden, act_dim) for _ in range(num_heads))
        self._np_cache: list | None = None

    def __getstate__(self):
        # numpy views must be rebuilt on the unpickled tensors, never pickled as copies
        state = super().__getstate__() if hasattr(super(), "__getstate__") else dict(self.__dict__)
        state = dict(state)
        state["_np_cache"] = None
        return state

    @property
    def num_heads(self) -> int:
        return len(self.heads)

    def add_head(self, copy_from: int | None = None) -> int:
        """Append a head: fresh random weights, or a copy of head ``copy_from``."""
        head = Head(self.hidden, self.act_dim)
        if copy_from is not None:
            head.load_state_dict(self.heads[copy_from].state_dict())
        self.heads.append(head)
        self._np_cache = None
        return len(self.heads) - 1

    # ---- torch path (updates) -------------------------------------------------------------
    def features(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.relu(self.trunk(obs))

    def dist_params(
        self, obs: torch.Tensor, head: int, h: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Gaussian mean (N, act) and log-std (act,) of head ``head``."""
        if h is None:
            h = self.features(obs)
        return self.heads[head](h), self.heads[head].log_std

    def heads_forward(self, h: torch.Tensor, heads: list[int]) -> tuple[torch.Tensor, torch.Tensor]:
        """Means (H, N, act) and log-stds (H, act) of several heads on trunk features h (N, d),
        as two batched matmuls instead of H separate forwards (the distillation's hot path)."""
        hs = [self.heads[k] for k in heads]
        w1 = torch.stack([x.fc.weight for x in hs]).transpose(1, 2)  # (H, d, d)
        b1 = torch.stack([x.fc.bias for x in hs]).unsqueeze(1)
        w2 = torch.stack([x.out.weight for x in hs]).transpose(1, 2)  # (H, d, act)
        b2 = torch.stack([x.out.bias for x in hs]).unsqueeze(1)
        z = torch.relu(torch.baddbmm(b1, h.expand(len(hs), *h.shape), w1))
        return torch.baddbmm(b2, z, w2), torch.stack([x.log_std for x in hs])

    def log_prob(self, obs: torch.Tensor, actions: torch.Tensor, head: int) -> torch.Tensor:
        mean, log_std = self.dist_params(obs, head)
        return gaussian_log_prob(mean, log_std, actions)

    # ---- numpy path (acting) --------------------------------------------------------------
    def _weights(self):
        if self._np_cache is None:

            def arr(p):
                return p.detach().numpy()

            self._np_cache = [
                (arr(self.trunk.weight).T, arr(self.trunk.bias)),
                [
                    (
                        arr(h.fc.weight).T,
                        arr(h.fc.bias),
                        arr(h.out.weight).T,
                        arr(h.out.bias),
                        arr(h.log_std),
                    )
                    for h in self.heads
                ],
            ]
        return self._np_cache

    def refresh_numpy_views(self) -> None:
        """Call after anything replaces parameter tensors (e.g. ``load_state_dict``)."""
        self._np_cache = None

    def act_numpy(
        self,
        obs: np.ndarray,
        heads: int | np.ndarray,
        rng: np.random.Generator,
        deterministic: bool = False,
    ) -> np.ndarray:
        """Sample actions for observations (B, obs_dim); ``heads`` is one head or one per row."""
        (tw, tb), hs = self._weights()
        h = obs.astype(np.float32) @ tw + tb
        np.maximum(h, 0, out=h)
        if np.ndim(heads) == 0:
            groups = [(int(heads), slice(None))]
            mean = None
        else:
            # runs of equal heads as slices: no masks, no copies when rows come sorted by
            # head (evaluation sorts its tasks so), still correct in any order
            heads = np.asarray(heads)
            cuts = [0, *(np.flatnonzero(heads[1:] != heads[:-1]) + 1), len(heads)]
            groups = [
                (int(heads[a]), slice(a, b)) for a, b in zip(cuts[:-1], cuts[1:], strict=True)
            ]
            mean = np.empty((len(obs), self.act_dim), dtype=np.float32)
            std = np.empty((len(obs), self.act_dim), dtype=np.float32)
        for k, rows in groups:
            w1, b1, w2, b2, log_std = hs[k]
            z = h[rows] @ w1 + b1
            np.maximum(z, 0, out=z)
            m = z @ w2 + b2
            if mean is None:
                mean, std = m, np.exp(log_std)
            else:
                mean[rows], std[rows] = m, np.exp(log_std)
        if deterministic:
            return mean.astype(np.float64)
        return mean + std * rng.standard_normal(mean.shape)


def gaussian_log_prob(
    mean: torch.Tensor, log_std: torch.Tensor, actions: torch.Tensor
) -> torch.Tensor:
    """Log-density of a diagonal Gaussian, summed over action dimensions."""
    z = (actions - mean) * torch.exp(-log_std)
    return -0.5 * (z.pow(2) + LOG_2PI).sum(-1) - log_std.sum(-1)


def gaussian_kl(
    mean_p: torch.Tensor, log_std_p: torch.Tensor, mean_q: torch.Tensor, log_std_q: torch.Tensor
) -> torch.Tensor:
    """KL(p || q) between diagonal Gaussians in closed form, summed over dimensions (N,)."""
    var_p = torch.exp(2 * log_std_p)
    var_q = torch.exp(2 * log_std_q)
    kl = log_std_q - log_std_p + (var_p + (mean_p - mean_q).pow(2)) / (2 * var_q) - 0.5
    return kl.sum(-1)
