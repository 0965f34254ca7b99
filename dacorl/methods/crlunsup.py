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

# The EWC maths is the EWC guard's (dacorl.methods.guards); CRL-Unsup is the composition
# reward_shift x single x [ewc] (dacorl.registry), its shift hooks in dacorl.methods.contexts.
from dacorl.methods.guards import EWCAnchors, Pair, diagonal_fisher, ewc_penalty

__all__ = [
    "EWCAnchors",
    "Pair",
    "RewardShiftDetector",
    "diagonal_fisher",
    "ewc_penalty",
    "family_value",
    "robust_threshold",
]


class RewardShiftDetector:
    """Short-minus-long moving average of training returns; fires once per drop.

    After a detection, :attr:`onset` says how many pushes back the drop began (0: the push
    that fired), by the rule in the module docstring.
    """

    def __init__(self, long_window: int, short_window: int, threshold: float, cooldown: int):
        if not 1 <= short_window <= long_window:
            raise ValueError(
                f"need 1 <= short_window <= long_window (got {short_window}, {long_window})"
            )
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
        older = list(self.long)[: len(self.long) - len(short)]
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


def family_value(table, family: str, override, key: str):
    """``override`` when set, else ``table[family]``; a clear error for an unknown family."""
    if override is not None:
        return override
    if family not in table:
        raise ValueError(
            f"method.{key} has no default for env.family={family!r} (defaults: "
            f"{', '.join(table)}); set method.{key} or add the family"
        )
    return table[family]
