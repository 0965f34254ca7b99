"""LLIRL's library of environment models: a CRP mixture fitted by one EM step per task
(docs/llirl.md; the method's description is in :mod:`dacorl.methods.llirl`).

All models live in stacked weight tensors (one batched matmul for K models) with a
hand-written Adam that takes a learning rate per model: exact per-model Adam.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from dacorl.methods.schemas import LLIRL_VARIANTS as VARIANTS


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
        return ModelStack(
            [torch.cat(ps).contiguous() for ps in zip(*(s.params for s in stacks), strict=True)]
        )

    def forward(self, x: torch.Tensor, params: list[torch.Tensor] | None = None) -> torch.Tensor:
        """(N, in) or (K, N, in) -> (K, N, out)."""
        w1, b1, w2, b2, w3, b3 = self.params if params is None else params
        if x.dim() == 2:
            x = x.expand(w1.shape[0], *x.shape)
        h = torch.relu(torch.baddbmm(b1, x, w1))
        h = torch.relu(torch.baddbmm(b2, h, w2))
        return torch.baddbmm(b3, h, w3)

    @torch.no_grad()
    def window_log_density(
        self, x: torch.Tensor, y: torch.Tensor, sigma: float, chunk: int = 8192
    ) -> torch.Tensor:
        """log N(y - f_k(x); 0, sigma^2 I) per model and window, (K, N)."""
        d = y.shape[1]
        const = -0.5 * d * math.log(2 * math.pi * sigma**2)
        out = [
            (
                -(self.forward(x[i : i + chunk]) - y[i : i + chunk]).pow(2).sum(-1) / (2 * sigma**2)
                + const
            )
            for i in range(0, len(x), chunk)
        ]
        return torch.cat(out, dim=1)

    def log_likelihood(
        self, x: torch.Tensor, y: torch.Tensor, sigma: float, product: bool = False
    ) -> np.ndarray:
        """Per model (K,): log of the mean over windows of the window densities (LLIRL's), or
        with ``product`` log of their product (the sum of the window log densities)."""
        lw = self.window_log_density(x, y, sigma).double()
        if product:
            return lw.sum(dim=1).numpy()
        return (torch.logsumexp(lw, dim=1) - math.log(lw.shape[1])).numpy()

    def fit(
        self,
        x: torch.Tensor,
        y: torch.Tensor,
        lr: np.ndarray,
        batch: int,
        order: np.ndarray,
        betas=(0.9, 0.999),
        eps: float = 1e-8,
    ) -> float:
        """Minibatch Adam on the MSE, model k at learning rate ``lr[k]``, over the rows of
        ``x``/``y`` in ``order`` (a permutation: one epoch), ``batch`` rows per step.

        Adam starts from zero moments every call (LLIRL makes a new optimiser per M-step),
        so the step counts agree across models and one stacked update is exact per model.
        Returns the mean loss over steps and models.
        """
        lr_t = torch.as_tensor(np.asarray(lr, dtype=np.float32)).view(-1, 1, 1)
        ps = [p.clone().requires_grad_(True) for p in self.params]
        m = [torch.zeros_like(p) for p in ps]
        v = [torch.zeros_like(p) for p in ps]
        losses = []
        for step, i in enumerate(range(0, len(order), batch), start=1):
            idx = torch.from_numpy(order[i : i + batch])
            err = self.forward(x[idx], ps) - y[idx]
            loss_k = err.pow(2).mean(dim=(1, 2))  # MSE per model (LLIRL's nn.MSELoss)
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
    """The CRP mixture of environment models and its shared initial model: one EM step per
    task (rules in the module docstring). Pure of any policy: usable and testable on its own."""

    def __init__(
        self,
        n_in: int,
        n_out: int,
        *,
        hidden: int,
        sigma: float,
        concentration: float,
        lr: float,
        batch: int,
        init_epochs: int,
        shared_pool: int,
        rng: np.random.Generator,
        variant: str = "original",
    ):
        if variant not in VARIANTS:
            raise ValueError(
                f"method.variant must be one of: {', '.join(VARIANTS)} (got {variant!r})"
            )
        if init_epochs < 1 or shared_pool < 1 or batch < 1:
            raise ValueError(
                "method.init_epochs, method.shared_pool and method.model_batch must be >= 1"
            )
        self.n_in, self.n_out, self.hidden = n_in, n_out, hidden
        self.sigma, self.alpha, self.lr, self.batch = float(sigma), float(concentration), lr, batch
        self.init_epochs, self.variant = int(init_epochs), variant
        self.product = variant == "product"  # the likelihood: product over the windows
        self.rng = rng
        self.models = ModelStack([])
        self.shared = ModelStack([])  # made at the first task
        self.counts: list[float] = []
        # reservoir sample of the windows of every task seen so far (the shared model's data)
        self.pool_x = torch.zeros(int(shared_pool), n_in)
        self.pool_y = torch.zeros(int(shared_pool), n_out)
        self.pool_seen = 0
        self.uids: list[int] = []  # per model, renewed whenever its parameters change
        self.next_uid = 0
        self.last: dict = {}

    @property
    def num_clusters(self) -> int:
        return self.models.size

    # -- the shared initial model ---------------------------------------------------------
    def _pool_add(self, x: torch.Tensor, y: torch.Tensor) -> None:
        """Reservoir sampling (Algorithm R): the pool stays a uniform sample of all windows."""
        cap, n = len(self.pool_x), self.pool_seen
        pos = n + np.arange(len(x))  # global index of each new window
        slot = np.where(pos < cap, pos, self.rng.integers(0, pos + 1))
        keep = slot < cap
        # a slot drawn twice in this batch holds the later window, as the sequential algorithm
        slot, rows = slot[keep], np.flatnonzero(keep)
        last = {int(s): int(r) for s, r in zip(slot, rows, strict=True)}
        s_idx = torch.tensor(list(last.keys()), dtype=torch.long)
        r_idx = torch.tensor(list(last.values()), dtype=torch.long)
        self.pool_x[s_idx], self.pool_y[s_idx] = x[r_idx], y[r_idx]
        self.pool_seen = n + len(x)

    def _train_shared(self, x: torch.Tensor, y: torch.Tensor) -> None:
        """After a task: the shared model learns the tasks seen so far (this one included)."""
        self._pool_add(x, y)
        n = min(self.pool_seen, len(self.pool_x))
        order = self.rng.integers(0, n, size=len(x))  # one task-epoch of uniform pool draws
        self.shared.fit(self.pool_x[:n], self.pool_y[:n], [self.lr], self.batch, order)

    # -- clustering -------------------------------------------------------------------------
    def _ll(self, stack: ModelStack, x: torch.Tensor, y: torch.Tensor) -> np.ndarray:
        """The task's log-likelihood under each model of ``stack``, by the variant's rule."""
        return stack.log_likelihood(x, y, self.sigma, product=self.product)

    def _log_prior(self) -> np.ndarray:
        """CRP over the K existing clusters (task counts) and a new one (concentration)."""
        w = np.append(self.counts, self.alpha)
        return np.log(w) - np.log(w.sum())

    def _uid(self) -> int:
        self.next_uid += 1
        return self.next_uid

    def assign(self, x: np.ndarray, y: np.ndarray) -> tuple[int, bool]:
        """One EM step on one task's windows; returns (label, whether a cluster was added)."""
        xt, yt = torch.from_numpy(x), torch.from_numpy(y)
        k = self.num_clusters
        if k == 0:  # the first task: LLIRL's nominal training of cluster 0's model and, on
            # the only task seen, of the shared model (fresh ones, trained side by side)
            pair = ModelStack.init(2, self.n_in, self.n_out, self.hidden)
            for _ in range(self.init_epochs):
                loss = pair.fit(xt, yt, [self.lr] * 2, self.batch, self.rng.permutation(len(xt)))
            self.models, self.shared = pair.select([0]), pair.select([1])
            self.counts, self.uids = [1.0], [self._uid()]
            self._pool_add(xt, yt)
            self.last = {
                "posterior": [1.0],
                "log_likelihood": self._ll(self.models, xt, yt).tolist(),
                "model_loss": loss,
            }
            return 0, True
        cand = ModelStack.concat([self.models, self.shared.select([0])])  # K clusters + new
        # E-step: posterior over the K clusters and the new one
        log_lik = self._ll(cand, xt, yt)
        log_post = self._log_prior() + log_lik
        post = np.exp(log_post - log_post.max())
        post /= post.sum()
        added = int(np.argmax(post)) == k  # the new cluster joins iff it is the MAP
        n = k + 1 if added else k
        # M-step: one epoch of Adam on the task at lr x posterior (renormalised over the
        # library). A model whose learning rate is 0 in float32 (the posterior underflowed)
        # would not move: it is left out of the stacked fit, exactly.
        lr = (self.lr * post[:n] / post[:n].sum()).astype(np.float32)
        moved = np.flatnonzero(lr > 0)
        fitted = cand.select(moved.tolist())
        loss = fitted.fit(xt, yt, lr[moved], self.batch, self.rng.permutation(len(xt)))
        for p_all, p_fit in zip(cand.params, fitted.params, strict=True):
            p_all[torch.from_numpy(moved)] = p_fit
        log_lik_after = log_lik[:n].copy()
        log_lik_after[moved] = self._ll(fitted, xt, yt)
        z = int(np.argmax(log_lik_after))  # the label: argmax likelihood after EM
        uids = [*self.uids, self._uid()][:n]
        for i in moved:
            uids[i] = self._uid()  # its parameters changed: cached likelihoods are stale
        if added and z != k:  # a new cluster that lost the label would hold no task
            n, added, log_lik_after, uids = k, False, log_lik_after[:k], uids[:k]
        self.models, self.uids = cand.select(list(range(n))), uids
        if added:
            self.counts.append(0.0)
        self.counts[z] += 1.0
        self._train_shared(xt, yt)
        self.last = {
            "posterior": post.tolist(),
            "log_likelihood": log_lik_after.tolist(),
            "log_likelihood_before": log_lik.tolist(),
            "model_loss": loss,
        }
        return z, added

    def infer(self, x: np.ndarray, y: np.ndarray) -> int:
        """Argmax likelihood cluster of one task's windows, no update."""
        ll = self._ll(self.models, torch.from_numpy(x), torch.from_numpy(y))
        return int(np.argmax(ll))

    def infer_many(
        self,
        x: np.ndarray,
        y: np.ndarray,
        task: np.ndarray,
        n_tasks: int,
        cache: dict | None = None,
    ) -> np.ndarray:
        """Argmax likelihood cluster of each of ``n_tasks`` tasks; ``task[i]`` is the task of
        window i. ``cache`` (model uid -> per-task log-likelihoods, for this same data) spares
        recomputing the models that have not changed since."""
        cache = {} if cache is None else cache
        todo = [i for i, u in enumerate(self.uids) if u not in cache]
        if todo:
            lw = (
                self.models.select(todo)
                .window_log_density(torch.from_numpy(x), torch.from_numpy(y), self.sigma)
                .double()
            )
            for j, i in enumerate(todo):
                ll = np.empty(n_tasks)
                for t in range(n_tasks):
                    lw_t = lw[j, torch.from_numpy(np.flatnonzero(task == t))]
                    # (the 1/W of the mean is common to all models of one task)
                    ll[t] = lw_t.sum() if self.product else torch.logsumexp(lw_t, dim=0)
                cache[self.uids[i]] = ll
        for u in set(cache) - set(self.uids):
            del cache[u]
        return np.stack([cache[u] for u in self.uids]).argmax(axis=0)
