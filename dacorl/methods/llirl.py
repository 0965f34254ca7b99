"""LLIRL (Wang et al. 2021): a CRP mixture of environment models, one policy per cluster.

Per task (SPEC 4, pinned where silent by the public LLIRL code, ``env_clustering.py``):

1. windows of H = 4 consecutive (state, action) pairs from the task's random-policy episodes
   (the runner's :class:`Exploration`) and their targets: the H rewards (reward type), the H
   next observations (next_state) or both; a random ``holdout`` share (0.3) of them is held out;
2. likelihood of windows under model k: mean over windows of N(residual; 0, sigma^2 I);
3. E-step: posterior ∝ CRP prior (cluster counts; the concentration for a new cluster) x the
   likelihood of the held-out windows under each component *fitted to the other windows*:
   the new cluster is a copy of the shared initial model fitted to the task alone; an existing
   cluster k is fitted to the task and, in every minibatch, as many of its own past windows
   (its replay). The fit is ``fit_epochs`` (2) epochs of Adam at lr 1e-3;
4. M-step: every fitted model moves by its posterior x its fitted displacement;
5. the new cluster joins the library iff it has the highest posterior (as in LLIRL's code);
   the label is the argmax likelihood (held-out windows) after EM over the library; the task's
   windows join the label's replay.

Why these rules, where LLIRL's code does otherwise:

- *Fitted held-out likelihood* (3). LLIRL scores the new cluster with the shared model as it
  is, pre-trained on the first 20 tasks of the sequence (look-ahead). Trained on the tasks seen
  so far instead, the shared model is, while K = 1, a model of exactly cluster 0's tasks: the
  new-cluster candidate and cluster 0 tie and a new cluster is never opened. More generally a
  point estimate "as is" is a poor stand-in for the CRP's new-table term, the predictive of the
  task under a fresh component: a task of a new cluster is explained by no existing model, nor
  by the average of them. Scoring each component by how well it predicts held-out windows of
  the task once fitted to the rest is that predictive, p(D_val | D_fit, component), for the new
  cluster and the existing ones alike; held-out windows keep the freshly fitted candidate from
  winning by fitting noise (the split follows LLIRL's ``Task`` class, ratio 0.7).
- *Existing clusters fit with their own windows* (3). A cluster's model must go on explaining
  the tasks already assigned to it (the M-step of a mixture maximises the likelihood of all of
  a component's data, not just the newest task's): half of each of its minibatches is its own
  windows (the newest ``replay_windows``). That is what breaks the K = 1 tie: cluster 0 cannot
  bend to a task that its own tasks contradict, the fresh candidate can. The clusters fitted
  are the ``fit_clusters`` (1) of highest posterior as they are; the others would move by a
  negligible posterior anyway (cost: one extra model per task instead of K).
- *Two epochs, posterior x displacement* (3, 4). SPEC's M-step is one epoch at lr 1e-3 x the
  posterior. With one epoch from the shared model a new cluster's fit does not overtake an
  existing model on the synthetic three-function test; two do. Scaling the displacement of the
  full-lr fit by the posterior equals the lr x posterior epochs to first order in the lr and
  spares a second pass. The label then agrees with the posterior's winner.
- *Added iff highest posterior* (5): LLIRL's code adds the candidate by the posterior before
  EM and labels by likelihood after; labelling alone lets near-ties of likelihood (every model
  explains a navigation task about equally: the task parameters are in the observation) open a
  new cluster at every step, the CRP prior ignored.
- *Shared initial model*: trained, in the E-step's stacked call, on the task and all kept
  windows (the tasks seen so far, never later ones): a generalist that new clusters start from.

All models live in stacked weight tensors (one batched matmul for K models) with a hand-written
Adam that takes a learning rate per model: exact per-model Adam, at the cost of one model.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from dacorl.algos import make_algo
from dacorl.context.features import Exploration
from dacorl.methods.base import Method
from dacorl.policy import MultiHeadPolicy
from dacorl.rollout import Rollout

TARGETS = ("reward", "next_state", "both")


# ---- data ------------------------------------------------------------------------------------
def make_windows(rollout: Rollout, horizon: int, target: str,
                 stride: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Model inputs, targets and the episode (column) of every window of ``horizon`` steps.

    Input: the window's (s_t, a_t) pairs flattened in time order; target: its rewards, its next
    observations (the observation after each step) or both. Only windows entirely inside an
    episode count; a window starts every ``stride`` steps.
    """
    if target not in TARGETS:
        raise ValueError(f"method.target must be one of: {', '.join(TARGETS)} (got {target!r})")
    obs, act, mask = rollout.obs, rollout.actions, rollout.mask
    steps, b = mask.shape
    if steps < horizon:
        raise ValueError(f"episodes of {steps} steps are shorter than the window H={horizon}")
    nxt = np.empty_like(obs)
    nxt[:-1] = obs[1:]
    last = mask.sum(axis=0) - 1  # episodes are contiguous from step 0
    nxt[last, np.arange(b)] = rollout.last_obs

    def win(a):  # (steps, B, ...) -> (steps-H+1, B, H, ...)
        v = np.lib.stride_tricks.sliding_window_view(a, horizon, axis=0)
        return np.moveaxis(v, -1, 2)

    x = np.concatenate([win(obs), win(act)], axis=-1)  # (W, B, H, d + a)
    parts = []
    if target in ("reward", "both"):
        parts.append(win(rollout.rewards))  # (W, B, H)
    if target in ("next_state", "both"):
        n = win(nxt)
        parts.append(n.reshape(n.shape[:2] + (-1,)))
    y = np.concatenate(parts, axis=-1)
    valid = mask[horizon - 1:].copy()  # the window's last step happened
    valid[np.arange(len(valid)) % stride != 0] = False
    cols = np.broadcast_to(np.arange(b), valid.shape)
    x = x.reshape(x.shape[:2] + (-1,))
    return (x[valid].astype(np.float32), y[valid].astype(np.float32), cols[valid])


# ---- the library of models -------------------------------------------------------------------
class ModelStack:
    """K MLPs (in -> hidden ReLU -> hidden ReLU -> out) as stacked (K, ...) weight tensors."""

    def __init__(self, params: list[torch.Tensor]):
        self.params = params  # W1 (K,in,h), b1 (K,1,h), W2 (K,h,h), b2, W3 (K,h,out), b3

    @classmethod
    def init(cls, k: int, n_in: int, n_out: int, hidden: int) -> ModelStack:
        """Fresh models with torch.nn.Linear's default initialisation."""
        ps = []
        for fan_in, fan_out in ((n_in, hidden), (hidden, hidden), (hidden, n_out)):
            layers = [torch.nn.Linear(fan_in, fan_out) for _ in range(k)]
            ps.append(torch.stack([lin.weight.detach().T for lin in layers]).contiguous())
            ps.append(torch.stack([lin.bias.detach()[None] for lin in layers]).contiguous())
        return cls(ps)

    @property
    def size(self) -> int:
        return 0 if not self.params else self.params[0].shape[0]

    def select(self, idx) -> ModelStack:
        return ModelStack([p[idx].clone() for p in self.params])

    @staticmethod
    def concat(stacks: list[ModelStack]) -> ModelStack:
        stacks = [s for s in stacks if s.size]
        return ModelStack([torch.cat(ps).contiguous()
                           for ps in zip(*(s.params for s in stacks), strict=True)])

    def forward(self, x: torch.Tensor, params: list[torch.Tensor] | None = None) -> torch.Tensor:
        """(N, in) or (K, N, in) -> (K, N, out)."""
        w1, b1, w2, b2, w3, b3 = self.params if params is None else params
        if x.dim() == 2:
            x = x.expand(w1.shape[0], *x.shape)
        h = torch.relu(torch.baddbmm(b1, x, w1))
        h = torch.relu(torch.baddbmm(b2, h, w2))
        return torch.baddbmm(b3, h, w3)

    @torch.no_grad()
    def window_log_density(self, x: torch.Tensor, y: torch.Tensor, sigma: float,
                           chunk: int = 8192) -> torch.Tensor:
        """log N(y - f_k(x); 0, sigma^2 I) per model and window, (K, N)."""
        d = y.shape[1]
        const = -0.5 * d * math.log(2 * math.pi * sigma**2)
        out = [(-(self.forward(x[i:i + chunk]) - y[i:i + chunk]).pow(2).sum(-1)
                / (2 * sigma**2) + const) for i in range(0, len(x), chunk)]
        return torch.cat(out, dim=1)

    def log_likelihood(self, x: torch.Tensor, y: torch.Tensor, sigma: float) -> np.ndarray:
        """log of the mean over windows of the window densities, per model (K,)."""
        lw = self.window_log_density(x, y, sigma).double()
        return (torch.logsumexp(lw, dim=1) - math.log(lw.shape[1])).numpy()

    def fit_epoch(self, x: torch.Tensor, y: torch.Tensor, lr: np.ndarray, batch: int,
                  rng: np.random.Generator, replay: list | None = None, replay_batch: int = 0,
                  betas=(0.9, 0.999), eps: float = 1e-8) -> float:
        """One epoch of minibatch Adam on the MSE over ``x``, model k at learning rate ``lr[k]``.

        ``replay[k]``, if given and not None, is model k's own ``(x, y)`` windows: every step
        adds ``replay_batch`` of them, drawn with replacement, to model k's minibatch, at the
        same weight as the task's (the model keeps explaining its cluster while it fits).
        Adam starts from zero moments every call (LLIRL makes a new optimiser per M-step),
        so the step counts agree across models and one stacked update is exact per model.
        """
        k = self.size
        lr_t = torch.as_tensor(np.asarray(lr, dtype=np.float32)).view(-1, 1, 1)
        use_replay = replay is not None and replay_batch > 0 and any(
            r is not None for r in replay)
        if use_replay:
            # the replay half: model k's windows, or the task's at weight 0 for a model without
            w_rep = torch.tensor([0.0 if r is None else 1.0 for r in replay]).view(-1, 1)
            replay = [(x, y) if r is None else r for r in replay]
        ps = [p.clone().requires_grad_(True) for p in self.params]
        m = [torch.zeros_like(p) for p in ps]
        v = [torch.zeros_like(p) for p in ps]
        order = rng.permutation(len(x))
        losses = []
        for step, i in enumerate(range(0, len(x), batch), start=1):
            idx = torch.from_numpy(order[i:i + batch])
            if use_replay:
                picks = [torch.from_numpy(rng.integers(len(rx), size=replay_batch))
                         for rx, _ in replay]
                rx = torch.stack([r[0][j] for r, j in zip(replay, picks, strict=True)])
                ry = torch.stack([r[1][j] for r, j in zip(replay, picks, strict=True)])
                xs = torch.cat([x[idx].expand(k, -1, -1), rx], 1)
                ys = torch.cat([y[idx].expand(k, -1, -1), ry], 1)
                w = torch.cat([torch.ones(k, len(idx)), w_rep.expand(k, replay_batch)], 1)
                err2 = (self.forward(xs, ps) - ys).pow(2).mean(-1)
                loss_k = (err2 * w).sum(1) / w.sum(1)
            else:
                err = self.forward(x[idx], ps) - y[idx]
                loss_k = err.pow(2).mean(dim=(1, 2))  # MSE per model
            grads = torch.autograd.grad(loss_k.sum(), ps)  # models do not share weights
            losses.append(loss_k.detach())
            c1, c2 = 1 - betas[0] ** step, 1 - betas[1] ** step
            with torch.no_grad():  # in-place, few passes: this loop is the M-step's cost
                for p, g, mm, vv in zip(ps, grads, m, v, strict=True):
                    mm.lerp_(g, 1 - betas[0])
                    vv.mul_(betas[1]).addcmul_(g, g, value=1 - betas[1])
                    denom = vv.sqrt().mul_(1 / math.sqrt(c2)).add_(eps)
                    p.addcdiv_(mm * lr_t, denom, value=-1 / c1)
        self.params = [p.detach() for p in ps]
        return float(torch.stack(losses).mean())


class ModelLibrary:
    """The CRP mixture of environment models with its shared initial model (one EM step per
    task, rules in the module docstring). Pure of any policy: usable and testable on its own."""

    def __init__(self, n_in: int, n_out: int, *, hidden: int, sigma: float,
                 concentration: float, lr: float, batch: int, rng: np.random.Generator,
                 holdout: float = 0.3, fit_epochs: int = 2, fit_clusters: int = 1,
                 replay_windows: int = 2048, replay_batch: int = 32):
        self.sigma, self.alpha, self.lr, self.batch = float(sigma), float(concentration), lr, batch
        if not 0.0 < holdout < 1.0:
            raise ValueError(f"method.holdout must be in (0, 1) (got {holdout})")
        if fit_epochs < 1 or fit_clusters < 1 or replay_windows < 1 or replay_batch < 1:
            raise ValueError("method.fit_epochs, fit_clusters, replay_windows and replay_batch "
                             "must be >= 1")
        self.holdout = float(holdout)
        self.fit_epochs, self.fit_clusters = int(fit_epochs), int(fit_clusters)
        self.replay_windows, self.replay_batch = int(replay_windows), int(replay_batch)
        self.rng = rng
        self.models = ModelStack([])
        self.shared = ModelStack.init(1, n_in, n_out, hidden)
        self.counts: list[float] = []
        self.replay: list[tuple[torch.Tensor, torch.Tensor]] = []  # per cluster: its windows
        self.last: dict = {}

    @property
    def num_clusters(self) -> int:
        return self.models.size

    def _seen(self) -> tuple[torch.Tensor, torch.Tensor] | None:
        """Every cluster's kept windows: the shared model's replay (the tasks seen so far)."""
        if not self.replay:
            return None
        return torch.cat([r[0] for r in self.replay]), torch.cat([r[1] for r in self.replay])

    def _keep(self, z: int, x: torch.Tensor, y: torch.Tensor) -> None:
        """Add a task's windows to cluster z's replay (the newest ``replay_windows`` kept)."""
        if z == len(self.replay):
            self.replay.append((x[:0], y[:0]))
        rx, ry = self.replay[z]
        n = self.replay_windows
        self.replay[z] = (torch.cat([rx, x])[-n:], torch.cat([ry, y])[-n:])

    def assign(self, x: np.ndarray, y: np.ndarray) -> tuple[int, bool]:
        """One EM step on one task's windows; returns (label, whether a cluster was added)."""
        xt, yt = torch.from_numpy(x), torch.from_numpy(y)
        k = self.num_clusters
        perm = self.rng.permutation(len(xt))
        n_val = min(len(xt) - 1, max(1, int(round(self.holdout * len(xt)))))
        val, fit = torch.from_numpy(perm[:n_val]), torch.from_numpy(perm[n_val:])
        xf, yf, xv, yv = xt[fit], yt[fit], xt[val], yt[val]
        cand = ModelStack.concat([self.models, self.shared.select([0])])  # K clusters + new
        replay = [*self.replay, None]  # the new cluster has no windows of its own yet
        log_prior = np.log(np.append(self.counts, self.alpha))  # CRP: counts, concentration
        # E-step: likelihood of the held-out windows under each component fitted to the fit
        # windows (cluster k anchored on its own windows, the new one on the task alone).
        # Only the fit_clusters existing clusters of highest posterior as they are get
        # fitted; the others keep their as-is likelihood. The shared model trains in the
        # same stacked call on the task and the seen windows (the tasks seen so far).
        log_lik_asis = cand.log_likelihood(xv, yv, self.sigma)
        log_lik = log_lik_asis.copy()
        top = np.argsort(-(log_prior + log_lik_asis)[:k], kind="stable")[:self.fit_clusters]
        fit_idx = [*top.tolist(), k]
        trial = ModelStack.concat([cand.select(fit_idx), self.shared])
        losses = [trial.fit_epoch(xf, yf, np.full(len(fit_idx) + 1, self.lr), self.batch,
                                  self.rng, [*(replay[i] for i in fit_idx), self._seen()],
                                  self.replay_batch) for _ in range(self.fit_epochs)]
        fitted = trial.select(list(range(len(fit_idx))))
        self.shared = trial.select([len(fit_idx)])
        log_lik[fit_idx] = fitted.log_likelihood(xv, yv, self.sigma)
        log_post = log_prior + log_lik
        post = np.exp(log_post - log_post.max())
        post /= post.sum()
        # M-step: each fitted model moves by its posterior x its full-lr displacement (= the
        # same epochs at lr x posterior, to first order in the lr; unfitted clusters have a
        # negligible posterior and stay)
        w = torch.from_numpy(post[fit_idx].astype(np.float32))
        idx = torch.tensor(fit_idx)
        for p_all, p_fit in zip(cand.params, fitted.params, strict=True):
            p0 = p_all[idx]
            p_all[idx] = p0 + w.view(-1, *([1] * (p0.dim() - 1))) * (p_fit - p0)
        # the new cluster joins the library iff it has the highest posterior (LLIRL's code);
        # the label is the argmax likelihood after EM over the library
        lib = cand if int(np.argmax(post)) == k else cand.select(list(range(k)))
        log_lik_after = lib.log_likelihood(xv, yv, self.sigma)
        z = int(np.argmax(log_lik_after))
        added = z == k  # (a new cluster that lost the label would stay empty: dropped)
        if added:
            self.models = cand
            self.counts.append(0.0)
        else:
            self.models = cand.select(list(range(k)))
            log_lik_after = log_lik_after[:k]
        self.counts[z] += 1.0
        self._keep(z, xt, yt)
        self.last = {"posterior": post.tolist(), "log_likelihood": log_lik_after.tolist(),
                     "log_likelihood_before": log_lik_asis.tolist(),
                     "log_likelihood_fitted": log_lik.tolist(),
                     "model_loss": float(losses[-1])}
        return z, added

    def infer(self, x: np.ndarray, y: np.ndarray) -> int:
        """Argmax likelihood cluster of one task's windows, no update."""
        ll = self.models.log_likelihood(torch.from_numpy(x), torch.from_numpy(y), self.sigma)
        return int(np.argmax(ll))

    def infer_many(self, x: np.ndarray, y: np.ndarray, n_tasks: int) -> np.ndarray:
        """Argmax likelihood clusters of ``n_tasks`` tasks with the same number of windows
        each, stored task-major in ``x``/``y``."""
        lw = self.models.window_log_density(torch.from_numpy(x), torch.from_numpy(y),
                                            self.sigma).double()
        lw = lw.view(lw.shape[0], n_tasks, -1)
        ll = torch.logsumexp(lw, dim=2)  # the 1/W of the mean is common to all models
        return ll.argmax(dim=0).numpy()


# ---- the method ------------------------------------------------------------------------------
def resolve_target(cfg) -> str:
    """``method.target`` if set, else by env name, else by env family (``method.targets``)."""
    m = cfg.method
    if m.target is not None:
        return str(m.target)
    for key in (cfg.env.name, cfg.env.family):
        if key in m.targets:
            return str(m.targets[key])
    raise ValueError(f"method.target has no default for env {cfg.env.name!r} / family "
                     f"{cfg.env.family!r}; set method.target to one of {', '.join(TARGETS)}")


class LLIRL(Method):
    def __init__(self, cfg, obs_dim: int, act_dim: int, rng: np.random.Generator):
        super().__init__()
        m = cfg.method
        self.name = m.name
        self.cfg = cfg
        self.rng = rng
        self.obs_dim, self.act_dim = obs_dim, act_dim
        self.H = int(m.window)
        self.target = resolve_target(cfg)
        n_in = self.H * (obs_dim + act_dim)
        n_out = self.H * ({"reward": 1, "next_state": obs_dim, "both": 1 + obs_dim}[self.target])
        self.stride = int(m.window_stride)
        self.library = ModelLibrary(n_in, n_out, hidden=int(m.model_hidden),
                                    sigma=float(m.sigma), concentration=float(m.concentration),
                                    lr=float(m.model_lr), batch=int(m.model_batch), rng=rng,
                                    holdout=float(m.holdout), fit_epochs=int(m.fit_epochs),
                                    fit_clusters=int(m.fit_clusters),
                                    replay_windows=int(m.replay_windows),
                                    replay_batch=int(m.replay_batch))
        self.policies: list[MultiHeadPolicy] = []
        self.algos = []
        self.current = 0
        self._version = 0  # bumps whenever the library changes: cached test keys go stale
        self._sel_cache: dict[int, dict] = {}

    @property
    def num_contexts(self) -> int:
        return self.library.num_clusters

    def _add_policy(self) -> None:
        policy = MultiHeadPolicy(self.obs_dim, self.act_dim, hidden=self.cfg.algo.hidden)
        if self.policies:  # a new cluster starts from a uniformly chosen existing policy
            src = self.policies[int(self.rng.integers(len(self.policies)))]
            policy.load_state_dict(src.state_dict())
            policy.refresh_numpy_views()
        self.policies.append(policy)
        self.algos.append(make_algo(self.cfg.algo, policy))

    def start_period(self, period, exploration, label):
        x, y, _ = make_windows(exploration.task_rollout(0), self.H, self.target,
                               self.stride)
        z, added = self.library.assign(x, y)
        if added:
            self._add_policy()
            self.events.append(("new_cluster", f"cluster {z} added (K={self.num_contexts})"))
        self.current = z
        self.assignments.append(z)
        self._version += 1
        return z

    def act(self, obs, rng):
        return self.policies[self.current].act_numpy(obs, 0, rng)

    def update(self, rollout):
        return self.algos[self.current].update(rollout, 0, None)

    def _test_windows(self, exploration: Exploration) -> tuple[np.ndarray, np.ndarray]:
        """A fixed subsample of ``test_windows`` windows per task (with replacement only when
        a task has fewer): the mean over windows at a fraction of the cost, every test."""
        n_w = int(self.cfg.method.test_windows)
        x, y, cols = make_windows(exploration.rollout, self.H, self.target, self.stride)
        task = cols // exploration.episodes
        rng = np.random.default_rng([int(self.cfg.seed), 7])
        picks = []
        for i in range(exploration.num_tasks):
            rows = np.flatnonzero(task == i)
            if n_w <= 0:
                raise ValueError("method.test_windows must be >= 1")
            picks.append(rng.choice(rows, n_w, replace=len(rows) < n_w))
        idx = np.concatenate(picks)
        return x[idx], y[idx]

    def select(self, exploration, labels):
        # The runner passes the same Exploration at every test (computed once per run); its
        # windows are cut once, and the keys recomputed only after the library changed.
        cached = self._sel_cache.get(id(exploration))
        if cached is None or cached["exploration"] is not exploration:
            x, y = self._test_windows(exploration)
            cached = {"exploration": exploration, "x": x, "y": y, "version": -1}
            self._sel_cache[id(exploration)] = cached
        if cached["version"] != self._version:
            cached["keys"] = self.library.infer_many(cached["x"], cached["y"],
                                                     exploration.num_tasks)
            cached["version"] = self._version
        return cached["keys"]

    def act_selected(self, obs, keys, rng, deterministic):
        keys = np.asarray(keys)
        out = np.empty((len(obs), self.act_dim))
        for k in np.unique(keys):
            rows = keys == k
            out[rows] = self.policies[int(k)].act_numpy(obs[rows], 0, rng, deterministic)
        return out

    def context_state(self):
        last = self.library.last
        return {"num_contexts": self.num_contexts, "counts": list(self.library.counts),
                "posterior": last.get("posterior", []),
                "log_likelihood": last.get("log_likelihood", [])}

    def summary_extra(self):
        return {"llirl": {"target": self.target, "window": self.H,
                          "cluster_counts": list(self.library.counts)}}


def build_llirl(cfg, obs_dim, act_dim, rng):
    return LLIRL(cfg, obs_dim, act_dim, rng)
