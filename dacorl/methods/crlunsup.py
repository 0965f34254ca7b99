"""CRL-Unsup (Lomonaco et al. 2020): reward-based shift detection + EWC consolidation (SPEC 4).

Detection. After each update the batch's mean episode return ``r_n`` (batch ``n`` is the one
update ``n`` trains on, collected with the parameters ``theta_n`` that update ``n`` starts
from) is pushed into a long (``L`` = 50) and a short (``s`` = 6) window;
``diff = mean(short) - mean(long)``. Once the long window is full, ``diff < threshold`` is a
detected shift: once per excursion below the threshold (re-armed when ``diff`` is back at or
above it) and never within ``cooldown`` updates of the previous detection.

Where the drop began. At a detection at update ``n`` the short window holds
``r_{n-s+1} .. r_n``; the long window's ``L - s`` older entries give the pre-drop level
``m_old``. The drop began at the *onset* ``c``: the first short-window entry with
``r_c < m_old + threshold`` (one exists whenever ``threshold <= 0``, because
``diff = (L - s) / L * (mean(short) - m_old)``; if none does, ``c`` is the short window's first
entry). The last batch before the drop is batch ``c - 1`` (between ``n - s`` and ``n - 1``), and
``theta* = theta_{c-1}``, the parameters that collected it. Errors go one way: a noisy
pre-drop entry below the bar moves ``c`` earlier, to an older batch of the same task, never to
a post-drop one. To have that batch at hand the method keeps the last ``s + 1`` batches
(valid steps' observations and actions) with the parameters that collected each.

Consolidation. The Fisher is the diagonal ``E[(d/dtheta log pi_theta*(a|s))^2]`` over the
valid steps (s, a) of batch ``c - 1`` at ``theta*``: per-step squared gradients of the
log-probability, no returns, advantages or losses in it, the same under REINFORCE and PPO (see
:func:`diagonal_fisher`). From then on ``lambda_ewc * sum_k sum_j F_kj (theta_j - theta*_kj)^2``
over every stored pair ``k`` joins the loss (:func:`ewc_penalty`; the method evaluates the same
sum in the merged form of :class:`EWCAnchors`, whose cost does not grow with the pairs).

No episodes are spent on detection or consolidation (the paper's Table VIII counts none for
CRL-Unsup): the consolidated batch is a training batch already collected.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import torch

from dacorl.algos import make_algo
from dacorl.methods.base import Method
from dacorl.policy import MultiHeadPolicy, gaussian_log_prob
from dacorl.rollout import Rollout

Pair = tuple[list[torch.Tensor], list[torch.Tensor]]  # (Fisher, anchor parameters)


class RewardShiftDetector:
    """Short-minus-long moving average of training returns; fires once per drop.

    After a detection, :attr:`onset` says how many pushes back the drop began (0: the push
    that fired), by the rule in the module docstring.
    """

    def __init__(self, long_window: int, short_window: int, threshold: float, cooldown: int):
        if not 1 <= short_window <= long_window:
            raise ValueError("need 1 <= short_window <= long_window "
                             f"(got {short_window}, {long_window})")
        self.long: deque[float] = deque(maxlen=long_window)
        self.short: deque[float] = deque(maxlen=short_window)
        self.threshold = float(threshold)
        self.cooldown = int(cooldown)
        self.diff = float("nan")
        self.onset: int | None = None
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
        self.onset = self._onset()
        return True

    def _onset(self) -> int:
        """Pushes back to the first short-window entry below the pre-drop level + threshold."""
        short = list(self.short)
        older = list(self.long)[:len(self.long) - len(short)]
        if older:
            bar = float(np.mean(older)) + self.threshold
            for i, r in enumerate(short):
                if r < bar:
                    return len(short) - 1 - i
        return len(short) - 1  # no pre-drop level, or no entry below it: the window's first


def robust_threshold(diffs, multiple: float) -> float:
    """``-multiple * sigma``, ``sigma = 1.4826 * MAD`` of the finite ``diff`` values.

    The threshold rule of docs/crlunsup.md: the MAD (about the median) scaled to a Gaussian's
    standard deviation measures the stationary noise of ``diff`` and ignores a minority of
    updates that follow real drops.
    """
    d = np.asarray(diffs, dtype=float)
    d = d[np.isfinite(d)]
    sigma = 1.4826 * float(np.median(np.abs(d - np.median(d))))
    return -float(multiple) * sigma


def diagonal_fisher(policy: MultiHeadPolicy, params: list[torch.Tensor], obs: torch.Tensor,
                    act: torch.Tensor, head: int = 0) -> list[torch.Tensor]:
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
        "trunk.weight": d1.pow(2).T @ obs.pow(2) / n, "trunk.bias": d1.pow(2).sum(0) / n,
        hp + "fc.weight": d2.pow(2).T @ x1.detach().pow(2) / n,
        hp + "fc.bias": d2.pow(2).sum(0) / n,
        hp + "out.weight": dm.pow(2).T @ x2.detach().pow(2) / n,
        hp + "out.bias": dm.pow(2).sum(0) / n,
        hp + "log_std": dls.pow(2).sum(0) / n,
    }
    return [fisher[name].detach() if name in fisher else torch.zeros_like(t)
            for name, t in zip(names, params, strict=True)]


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
        if not self._a:
            self._a = [torch.zeros_like(f) for f in f64]
            self._b = [torch.zeros_like(f) for f in f64]
            self._c = [torch.zeros_like(f) for f in f64]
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
        for p, w, mu in zip(params, self.weight, self.centre, strict=True):
            total = total + (w * (p - mu).pow(2)).sum()
        return lam * (total + self.const)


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
        self.anchors = EWCAnchors()
        self.last_pair: Pair | None = None  # the latest (F, theta*), for inspection
        # (update n, theta_n, obs, act) of the last s + 1 batches: theta_n collected batch n
        self.history: deque = deque(maxlen=m.short_window + 1)
        self.detected_shifts: list[int] = []  # updates (= global iterations) of the detections
        self.consolidated_batches: list[int] = []  # the batch (update) each Fisher came from
        self.segment = 0
        self._updates = 0  # == the runner's global iteration (one update per iteration)

    @property
    def num_contexts(self) -> int:
        return self.segment + 1  # detected segments

    @property
    def consolidations(self) -> int:
        return self.anchors.count

    def start_period(self, period, exploration, label):
        self.assignments.append(self.segment)
        return self.segment

    def act(self, obs, rng):
        return self.policy.act_numpy(obs, 0, rng)

    def update(self, rollout: Rollout):
        self._updates += 1
        m = rollout.mask
        self.history.append((self._updates,
                             [p.detach().clone() for p in self.policy.parameters()],
                             torch.from_numpy(rollout.obs[m].astype(np.float32)),
                             torch.from_numpy(rollout.actions[m].astype(np.float32))))
        extra = self._ewc_loss if self.anchors.count else None
        losses = self.algo.update(rollout, 0, extra)
        fired = self.detector.push(float(rollout.episode_returns.mean()))
        if np.isfinite(self.detector.diff):
            losses["reward_diff"] = self.detector.diff
        if fired:
            self.segment += 1
            # Detections lag the change they see: this period is where the new segment begins.
            self.assignments[-1] = self.segment
            self.detected_shifts.append(self._updates)
            batch = self._consolidate(self.detector.onset)
            self.events.append(("shift", f"reward shift detected: diff {self.detector.diff:.3f} "
                                f"< threshold {self.threshold:g}; segment {self.segment}; drop "
                                f"began at batch {batch + 1}; consolidation "
                                f"{self.consolidations} on batch {batch}"))
        return losses

    def _consolidate(self, onset: int) -> int:
        """Store (F, theta*) of the batch just before the drop's onset; return its update."""
        n_back = min(onset + 1, len(self.history) - 1)  # history[-1] is this update's batch
        update, anchor, obs, act = self.history[-1 - n_back]
        fisher = diagonal_fisher(self.policy, anchor, obs, act)
        self.anchors.add(fisher, anchor)
        self.last_pair = (fisher, anchor)
        self.consolidated_batches.append(update)
        return update

    def _ewc_loss(self, obs: torch.Tensor):
        pen = self.anchors.penalty(list(self.policy.parameters()), self.lambda_ewc)
        return pen, {"loss_ewc": pen.item()}

    def select(self, exploration, labels):
        return np.zeros(len(labels), dtype=int)

    def act_selected(self, obs, keys, rng, deterministic):
        return self.policy.act_numpy(obs, 0, rng, deterministic)

    def context_state(self):
        return {"num_contexts": self.num_contexts, "consolidations": self.consolidations}

    def summary_extra(self):
        return {"detected_shifts": list(self.detected_shifts),
                "consolidations": int(self.consolidations),
                "consolidated_batches": list(self.consolidated_batches),
                "crlunsup": {"threshold": self.threshold, "lambda_ewc": self.lambda_ewc,
                             "long_window": self.detector.long.maxlen,
                             "short_window": self.detector.short.maxlen,
                             "cooldown": self.detector.cooldown,
                             "fisher": "per-step E[(grad log pi(a|s))^2], last batch before "
                                       "the drop, at the parameters that collected it"}}


def build_crlunsup_ewc(cfg, obs_dim, act_dim, rng):
    return CRLUnsupEWC(cfg, obs_dim, act_dim, rng)
