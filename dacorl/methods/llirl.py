"""LLIRL (Wang et al. 2021): a CRP mixture of environment models, one policy per cluster.

What LLIRL does here (SPEC 4; where SPEC is silent, facts from the authors' public code,
``env_clustering.py`` and ``myrllib/mixture``; docs/llirl.md has the measurements):

- *Data.* A task's random-policy episodes (the runner's :class:`Exploration`, 16 episodes) are
  cut into windows of H = 4 consecutive (state, action) pairs, one starting at every step
  (``window_stride`` 1, as LLIRL's ``construct_env_io``); the target is the window's rewards
  (Type I, MuJoCo), next states (Type II) or both (Type III). The states are the RAW
  observations, the task parameters removed (``Exploration.raw_index``): LLIRL's models never
  see the task parameters; with them in the input one model predicts every task and the
  clustering collapses. The policies keep the augmented observation (paper l.461).
- *Models.* 2 x 200 ReLU MLPs. The first task's model is trained by LLIRL's nominal training
  (``init_epochs`` = 10 epochs of Adam, lr 1e-3, batch 32).
- *Shared initial model* (the new cluster's starting point). LLIRL pre-trains it on the first
  20 tasks of the sequence, a look-ahead. Here it is trained on the tasks seen so far: the
  nominal training on the first task, then after every task one epoch's worth of Adam steps
  (as many as the task has minibatches) on minibatches drawn uniformly from a reservoir sample
  (``shared_pool`` windows) of the windows of every task seen so far. It never sees a task
  before that task has been clustered.
- *One EM step per task* (``variant: original``, SPEC 4). E: likelihood of the task under model k =
  mean over windows of N(residual; 0, sigma^2 I), sigma 0.25; prior = CRP with concentration
  1.0 over the existing clusters (their task counts) and one new cluster (a copy of the shared
  model); posterior = prior x likelihood over the K + 1. The new cluster joins the library iff
  it is the posterior's argmax (as LLIRL's code decides it, before EM). M: every model of the
  library gets one epoch of Adam on the task's windows at lr 1e-3 x its posterior (renormalised
  over the library; a fresh optimiser per M-step, as LLIRL). Label = argmax likelihood after
  EM; the task counts for its label (a new cluster that lost the label is dropped: it would
  hold no task).
- *A new cluster's policy* is a copy of a uniformly chosen existing policy; the first is fresh.
- *Test time.* Each test task's cluster is inferred the same way, argmax likelihood over the
  library of its exploration windows (no update); its policy acts.

Where this departs from LLIRL's code, besides the shared model: the posterior is Bayes' rule
in log space (LLIRL's code softmax-normalises the linear likelihood values, with a
temperature of 1 before EM and 100 in the EM step); the CRP counts are the labels (LLIRL's
code counts the pre-EM selection, which can differ from the label).

``variant: product`` (the default) changes one thing: a task's likelihood under a model is
the *product* over its windows of N(residual; 0, sigma^2 I) (the sum of the window log
densities) instead of their mean, everywhere (E-step, label, test time). Why: the log of a
mean of densities is bounded by the best-fitting windows (a few nats between any two models
on navigation), while the CRP prior of a cluster of n tasks grows as log n; the original's
posterior is then the prior's, and one cluster takes almost every task (docs/llirl.md: K 1-3,
ARI ~0 on every navigation type). The product is the likelihood of all the windows; it has no
parameter of its own.

The method is the composition env_models x networks x [] (``dacorl.registry``): this module
holds its data (windows of raw-state exploration) and the clustering replay; the model library
is in :mod:`dacorl.methods.env_models`; ``dacorl.methods.contexts.EnvModelContexts`` adapts it.
"""

from __future__ import annotations

import numpy as np
import torch

from dacorl.methods.env_models import ModelLibrary, ModelStack
from dacorl.methods.schemas import LLIRL_TARGETS, LLIRL_VARIANTS
from dacorl.rollout import Rollout

TARGETS, VARIANTS = LLIRL_TARGETS, LLIRL_VARIANTS
__all__ = [
    "TARGETS",
    "VARIANTS",
    "ModelLibrary",
    "ModelStack",
    "cluster_sequence",
    "make_windows",
    "raw_rollout",
    "resolve_target",
]


# ---- data ------------------------------------------------------------------------------------
def raw_rollout(rollout: Rollout, raw_index: np.ndarray | None) -> Rollout:
    """The rollout with its observations reduced to the raw observation (no task parameters)."""
    if raw_index is None:
        raise ValueError("LLIRL needs the raw observation: the Exploration has no raw_index")
    return Rollout(
        rollout.obs[..., raw_index],
        rollout.actions,
        rollout.rewards,
        rollout.mask,
        rollout.last_obs[..., raw_index],
    )


def make_windows(
    rollout: Rollout, horizon: int, target: str, stride: int = 1
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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
    valid = mask[horizon - 1 :].copy()  # the window's last step happened
    valid[np.arange(len(valid)) % stride != 0] = False
    cols = np.broadcast_to(np.arange(b), valid.shape)
    x = x.reshape(x.shape[:2] + (-1,))
    return (x[valid].astype(np.float32), y[valid].astype(np.float32), cols[valid])


# ---- the method ------------------------------------------------------------------------------
def resolve_target(cfg) -> str:
    """``method.target`` if set, else by env name, else by env family (``method.targets``)."""
    m = cfg.method
    if m.target is not None:
        return str(m.target)
    for key in (cfg.env.name, cfg.env.family):
        if key in m.targets:
            return str(m.targets[key])
    raise ValueError(
        f"method.target has no default for env {cfg.env.name!r} / family "
        f"{cfg.env.family!r}; set method.target to one of {', '.join(TARGETS)}"
    )


# ---- clustering only, as a run does it (docs/llirl.md) ------------------------------------
def cluster_sequence(cfg) -> dict:
    """LLIRL's clustering of ``cfg``'s task sequence with the run's streams (torch seed, the
    method's generator, the context-detection exploration), no policy training: what a run's
    ``context_assignments`` are. Returns K, ARI, the counts and the assignments."""
    from dacorl import streams
    from dacorl.build import build_method, build_setup
    from dacorl.context import explore
    from dacorl.metrics import adjusted_rand_index

    setup = build_setup(cfg)
    family, seq = setup.family, setup.tasks
    torch.manual_seed(cfg.seed)
    method = build_method(cfg, setup)
    feat_rng = streams.learning(cfg.seed, "detection")
    for period in range(seq.num_tasks):
        expl = explore(
            family,
            seq.params[period : period + 1],
            seq.perm,
            cfg.context.feature_episodes,
            feat_rng,
        )
        method.start_period(period, expl, int(seq.labels[period]))
    z = method.assignments
    return {
        "env": cfg.env.name,
        "tasks_seed": int(cfg.tasks.seed),
        "variant": str(cfg.method.variant),
        "K": method.num_contexts,
        "ari": float(adjusted_rand_index(seq.labels, z)),
        "counts": [int(c) for c in method.contexts.library.counts],
        "assignments": [int(a) for a in z],
        "labels": seq.labels.tolist(),
    }


def main(argv: list[str] | None = None) -> None:
    """``python -m dacorl.methods.llirl env=navigation_type1 tasks.seed=1 [method.variant=..]``:
    prints the clustering of a run (JSON), in a few seconds instead of a run's minutes."""
    import json
    import sys

    from dacorl.config import compose_config
    from dacorl.threads import use_one_thread

    use_one_thread()
    cfg = compose_config(["method=llirl", *(sys.argv[1:] if argv is None else argv)])
    out = cluster_sequence(cfg)
    print(json.dumps({k: out[k] for k in ("env", "tasks_seed", "variant", "K", "ari", "counts")}))


if __name__ == "__main__":
    main()
