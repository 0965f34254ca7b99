"""Head layouts: which policy parameters act and learn for context z (registry.HEAD_LAYOUTS).

A layout owns its network(s) and their base algorithm. It exposes the network being trained
(``policy``) and its trained head (``head``) to the forgetting guards, and maps test-time
context keys to the parameters that act.
"""

from __future__ import annotations

import numpy as np

from dacorl.algos import make_algo
from dacorl.policy import MultiHeadPolicy
from dacorl.registry import HEAD_INITS
from dacorl.rollout import Rollout


class SharedHeads:
    """A shared trunk with heads: ``single`` (one head for all), ``expandable`` (a head per new
    context, initialised by ``head_init``, SPEC 2.3) or ``fixed`` (``num_heads`` heads from the
    start, fresh random weights each: CDKD)."""

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        algo_cfg,
        *,
        mode: str,
        head_init: str,
        rng: np.random.Generator,
        num_heads: int = 1,
    ):
        if head_init not in HEAD_INITS:
            raise ValueError(f"head_init must be one of {', '.join(HEAD_INITS)}")
        self.mode, self.head_init, self.rng = mode, head_init, rng
        self.policy = MultiHeadPolicy(obs_dim, act_dim, hidden=algo_cfg.hidden)
        self.algo = make_algo(algo_cfg, self.policy)
        for _ in range(num_heads - 1):
            self.policy.add_head()
            self.algo.add_params(self.policy.heads[-1].parameters())
        self.head = 0

    @property
    def single(self) -> bool:
        return self.mode == "single"

    def start_period(self, z: int, contexts) -> None:
        if self.mode == "expandable" and z >= self.policy.num_heads:
            self._add_head(contexts)
        self.head = 0 if self.single else z

    def _add_head(self, contexts) -> None:
        existing = self.policy.num_heads
        if self.head_init == "random":
            source = None
        elif self.head_init == "random_head":
            source = int(self.rng.integers(existing))
        else:  # nearest_head: the head whose context centroid is nearest to the new one's
            cents = contexts.centroids
            d = ((cents[:existing] - cents[existing]) ** 2).sum(axis=1)
            source = int(np.argmin(d))
        self.policy.add_head(copy_from=source)
        self.algo.add_params(self.policy.heads[-1].parameters())

    def act(self, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        return self.policy.act_numpy(obs, self.head, rng)

    def update(self, rollout: Rollout, extra_loss) -> dict:
        return self.algo.update(rollout, self.head, extra_loss)

    def act_selected(self, obs, keys, rng, deterministic):
        return self.policy.act_numpy(obs, keys, rng, deterministic)

    def state_dict(self) -> dict:
        return {
            "num_heads": self.policy.num_heads,
            "policy": self.policy.state_dict(),
            "algo": self.algo.state_dict(),
            "head": self.head,
        }

    def load_state_dict(self, state: dict) -> None:
        while self.policy.num_heads < state["num_heads"]:  # heads added during the run
            self.policy.add_head()
            self.algo.add_params(self.policy.heads[-1].parameters())
        self.policy.load_state_dict(state["policy"])
        self.policy.refresh_numpy_views()
        self.algo.load_state_dict(state["algo"])
        self.head = int(state["head"])


class SeparateNetworks:
    """One whole network (one head) per context, each with its own optimiser (LLIRL). A new
    context's network copies a uniformly chosen existing one; the first is fresh."""

    single = False
    head = 0

    def __init__(self, obs_dim: int, act_dim: int, algo_cfg, *, rng: np.random.Generator):
        self.obs_dim, self.act_dim, self.algo_cfg, self.rng = obs_dim, act_dim, algo_cfg, rng
        self.policies: list[MultiHeadPolicy] = []
        self.algos = []
        self.current = 0

    @property
    def policy(self) -> MultiHeadPolicy:
        return self.policies[self.current]

    def start_period(self, z: int, contexts) -> None:
        if z >= len(self.policies):
            self._add_network()
        self.current = z

    def _add_network(self) -> None:
        policy = MultiHeadPolicy(self.obs_dim, self.act_dim, hidden=self.algo_cfg.hidden)
        if self.policies:  # a new cluster starts from a uniformly chosen existing policy
            src = self.policies[int(self.rng.integers(len(self.policies)))]
            policy.load_state_dict(src.state_dict())
            policy.refresh_numpy_views()
        self.policies.append(policy)
        self.algos.append(make_algo(self.algo_cfg, policy))

    def state_dict(self) -> dict:
        return {
            "policies": [p.state_dict() for p in self.policies],
            "algos": [a.state_dict() for a in self.algos],
            "current": self.current,
        }

    def load_state_dict(self, state: dict) -> None:
        self.policies, self.algos = [], []
        for weights, algo_state in zip(state["policies"], state["algos"], strict=True):
            policy = MultiHeadPolicy(self.obs_dim, self.act_dim, hidden=self.algo_cfg.hidden)
            policy.load_state_dict(weights)
            policy.refresh_numpy_views()
            algo = make_algo(self.algo_cfg, policy)
            algo.load_state_dict(algo_state)
            self.policies.append(policy)
            self.algos.append(algo)
        self.current = int(state["current"])

    def act(self, obs, rng):
        return self.policy.act_numpy(obs, 0, rng)

    def update(self, rollout, extra_loss):
        return self.algos[self.current].update(rollout, 0, extra_loss)

    def act_selected(self, obs, keys, rng, deterministic):
        keys = np.asarray(keys)
        out = np.empty((len(obs), self.act_dim))
        for k in np.unique(keys):
            rows = keys == k
            out[rows] = self.policies[int(k)].act_numpy(obs[rows], 0, rng, deterministic)
        return out
