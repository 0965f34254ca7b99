"""EWC (Kirkpatrick et al.; CRL-Unsup's guard, SPEC 4): the diagonal Fisher, the penalty.

``lambda_ewc sum_k F_k (theta - theta*_k)^2`` over stored pairs (Fisher, anchor), a pair per
task boundary (``trigger`` ``period``) or per detected reward shift (``shift``, CRL-Unsup:
docs/crlunsup.md). Every name here is importable from :mod:`dacorl.methods.guards` as well.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import torch

from dacorl.methods.guard_base import Guard
from dacorl.policy import MultiHeadPolicy, gaussian_log_prob
from dacorl.state import from_plain, load_vars, plain_vars, to_plain

Pair = tuple[list[torch.Tensor], list[torch.Tensor]]  # (Fisher, anchor parameters)
EWC_TRIGGERS = ("period", "shift")


def diagonal_fisher(
    policy: MultiHeadPolicy,
    params: list[torch.Tensor],
    obs: torch.Tensor,
    act: torch.Tensor,
    head: int = 0,
) -> list[torch.Tensor]:
    """Diagonal Fisher ``mean_n (d log pi(a_n|s_n) / d theta)^2`` at ``params``.

    ``params`` are tensors aligned with ``policy.parameters()`` (e.g. a snapshot); ``obs`` (N,
    obs_dim) and ``act`` (N, act_dim) the batch's valid steps. Per-step gradients, exactly, in
    closed form: a linear layer's per-step weight gradient is the outer product of the
    gradient at its output ``delta_n`` and its input ``x_n``, so the sum of its squares over
    steps is ``(delta^2)^T (x^2)``, one matmul. The deltas come from one backward pass of
    ``sum_n log pi(a_n|s_n)`` to the layers' pre-activations (step n's log-probability depends
    on step n's pre-activations only). Cost: one forward and one backward of the batch plus
    three matmuls, about that of one REINFORCE update (vs N separate backward passes).
    Parameters of other heads (unused by ``head``) get zeros.
    """
    names = [n for n, _ in policy.named_parameters()]
    p = dict(zip(names, params, strict=True))
    hp = f"heads.{head}."
    w0, b0 = p["trunk.weight"].detach(), p["trunk.bias"].detach()
    w1, b1 = p[hp + "fc.weight"].detach(), p[hp + "fc.bias"].detach()
    w2, b2 = p[hp + "out.weight"].detach(), p[hp + "out.bias"].detach()
    log_std = p[hp + "log_std"].detach()

    u1 = (obs @ w0.T + b0).requires_grad_(True)
    x1 = torch.relu(u1)
    u2 = x1 @ w1.T + b1
    x2 = torch.relu(u2)
    mean = x2 @ w2.T + b2
    ls = log_std.expand(len(obs), -1).clone().requires_grad_(True)
    lp = gaussian_log_prob(mean, ls, act)
    d1, d2, dm, dls = torch.autograd.grad(lp.sum(), [u1, u2, mean, ls])
    n = max(len(obs), 1)
    fisher = {
        "trunk.weight": d1.pow(2).T @ obs.pow(2) / n,
        "trunk.bias": d1.pow(2).sum(0) / n,
        hp + "fc.weight": d2.pow(2).T @ x1.detach().pow(2) / n,
        hp + "fc.bias": d2.pow(2).sum(0) / n,
        hp + "out.weight": dm.pow(2).T @ x2.detach().pow(2) / n,
        hp + "out.bias": dm.pow(2).sum(0) / n,
        hp + "log_std": dls.pow(2).sum(0) / n,
    }
    return [
        fisher[name].detach() if name in fisher else torch.zeros_like(t)
        for name, t in zip(names, params, strict=True)
    ]


def ewc_penalty(params: list[torch.Tensor], pairs: list[Pair], lam: float) -> torch.Tensor:
    """lambda * sum over stored (F, theta*) of sum_j F_j (theta_j - theta*_j)^2 (reference)."""
    total = params[0].new_zeros(())
    for fisher, anchor in pairs:
        for p, f, a in zip(params, fisher, anchor, strict=True):
            total = total + (f * (p - a).pow(2)).sum()
    return lam * total


class EWCAnchors:
    """The stored pairs' penalty in merged form, O(parameters) whatever the number of pairs.

    ``sum_k F_k (theta - a_k)^2 = A (theta - mu)^2 + sum_k F_k (a_k - mu)^2`` with
    ``A = sum_k F_k`` and ``mu = sum_k F_k a_k / A`` (per coordinate; ``mu = 0`` where A = 0),
    so the penalty and its gradient equal :func:`ewc_penalty`'s over all pairs. Sums are kept
    in float64; the constant is recomputed at each consolidation.
    """

    def __init__(self):
        self.count = 0
        self._a: list[torch.Tensor] = []  # sum_k F_k            (float64)
        self._b: list[torch.Tensor] = []  # sum_k F_k a_k        (float64)
        self._c: list[torch.Tensor] = []  # sum_k F_k a_k^2      (float64)
        self.weight: list[torch.Tensor] = []  # A, float32
        self.centre: list[torch.Tensor] = []  # mu, float32
        self.const = 0.0

    def add(self, fisher: list[torch.Tensor], anchor: list[torch.Tensor]) -> None:
        f64 = [f.detach().double() for f in fisher]
        a64 = [a.detach().double() for a in anchor]
        for acc in (self._a, self._b, self._c):  # new heads since the last: zero sums
            acc.extend(torch.zeros_like(f) for f in f64[len(acc) :])
        for i, (f, a) in enumerate(zip(f64, a64, strict=True)):
            self._a[i] += f
            self._b[i] += f * a
            self._c[i] += f * a * a
        self.count += 1
        self.weight, self.centre, const = [], [], 0.0
        for a_, b_, c_ in zip(self._a, self._b, self._c, strict=True):
            mu = torch.where(a_ > 0, b_ / a_.clamp_min(1e-300), torch.zeros_like(a_))
            const += float((c_ - a_ * mu * mu).clamp_min(0).sum())
            self.weight.append(a_.float())
            self.centre.append(mu.float())
        self.const = const

    def penalty(self, params: list[torch.Tensor], lam: float) -> torch.Tensor:
        total = params[0].new_zeros(())
        # parameters added after the last consolidation (a new head, last in order) are free
        for p, w, mu in zip(params[: len(self.weight)], self.weight, self.centre, strict=True):
            total = total + (w * (p - mu).pow(2)).sum()
        return lam * (total + self.const)


class EWC(Guard):
    """Elastic weight consolidation with a pair (Fisher, anchor) per consolidation.

    The guard keeps the last ``history`` batches (valid steps' observations, actions, the head
    that acted and the parameters that collected them). ``trigger="shift"``: at a detected
    shift whose drop began ``onset`` pushes back, the batch just before the drop is
    consolidated (CRL-Unsup, docs/crlunsup.md). ``trigger="period"``: when a task ends, its last
    batch is.
    """

    name = "ewc"

    def __init__(
        self,
        lambda_ewc: float,
        *,
        trigger: str,
        history: int,
        summary_key: str = "ewc",
        summary_info: dict | None = None,
    ):
        if trigger not in EWC_TRIGGERS:
            raise ValueError(
                f"method.ewc_trigger must be one of {', '.join(EWC_TRIGGERS)} (got {trigger!r})"
            )
        self.lambda_ewc = float(lambda_ewc)
        self.trigger = trigger
        self.anchors = EWCAnchors()
        self.last_pair: Pair | None = None  # the latest (F, theta*), for inspection
        # (update n, theta_n, obs, act, head) of the last batches: theta_n collected batch n
        self.history: deque = deque(maxlen=int(history))
        self.consolidated_batches: list[int] = []  # the batch (update) each Fisher came from
        self.summary_key = summary_key
        self.summary_info = dict(summary_info or {})

    @property
    def consolidations(self) -> int:
        return self.anchors.count

    def before_period(self, layout, period):
        if self.trigger == "period" and period > 0 and self.history:
            self.consolidate(layout.policy, 0)

    def before_update(self, layout, rollout, update):
        m = rollout.mask
        self.history.append(
            (
                update,
                [p.detach().clone() for p in layout.policy.parameters()],
                torch.from_numpy(rollout.obs[m].astype(np.float32)),
                torch.from_numpy(rollout.actions[m].astype(np.float32)),
                int(layout.head),
            )
        )

    def on_shift(self, layout, onset):
        if self.trigger != "shift":
            return ""
        n_back = min(onset + 1, len(self.history) - 1)  # history[-1] is this update's batch
        batch = self.consolidate(layout.policy, n_back)
        return (
            f"drop began at batch {batch + 1}; consolidation {self.consolidations} on batch {batch}"
        )

    def consolidate(self, policy: MultiHeadPolicy, n_back: int) -> int:
        """Store (F, theta*) of the batch ``n_back`` before the latest; return its update."""
        update, anchor, obs, act, head = self.history[-1 - n_back]
        fisher = diagonal_fisher(policy, anchor, obs, act, head)
        self.anchors.add(fisher, anchor)
        self.last_pair = (fisher, anchor)
        self.consolidated_batches.append(update)
        return update

    def loss_fn(self, layout):
        if not self.anchors.count:
            return None

        def ewc_loss(obs):
            pen = self.anchors.penalty(list(layout.policy.parameters()), self.lambda_ewc)
            return pen, {"loss_ewc": pen.item()}

        return ewc_loss

    def context_state(self):
        return {"consolidations": self.consolidations}

    def state_dict(self):
        return {
            "anchors": plain_vars(self.anchors),
            "last_pair": to_plain(self.last_pair),
            "history": to_plain(self.history),
            "consolidated_batches": list(self.consolidated_batches),
        }

    def load_state_dict(self, state, layout):
        load_vars(self.anchors, state["anchors"])
        self.last_pair = from_plain(state["last_pair"])
        self.history = from_plain(state["history"])
        self.consolidated_batches = list(state["consolidated_batches"])

    def summary_extra(self):
        where = (
            "last batch before the drop" if self.trigger == "shift" else "last batch of each task"
        )
        return {
            "consolidations": int(self.consolidations),
            "consolidated_batches": list(self.consolidated_batches),
            self.summary_key: {
                **self.summary_info,
                "lambda_ewc": self.lambda_ewc,
                "fisher": f"per-step E[(grad log pi(a|s))^2], {where}, at "
                "the parameters that collected it",
            },
        }
