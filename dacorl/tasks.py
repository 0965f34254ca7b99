"""Task sequences of a dynamic environment (SPEC 1.1), a pure function of (env, tasks.seed)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dacorl import streams
from dacorl.envs.base import TaskFamily


@dataclass(frozen=True)
class TaskSequence:
    params: np.ndarray  # (T, p) task parameters in training order
    labels: np.ndarray  # (T,) generating-cluster label of each task
    unseen_params: np.ndarray  # (U, p) held-out tasks from the same clusters (Table V)
    unseen_labels: np.ndarray  # (U,)
    centres: np.ndarray  # (C, p) cluster centres
    perm: np.ndarray  # (obs_dim,) fixed permutation of concat(raw_obs, params)

    @property
    def num_tasks(self) -> int:
        return len(self.params)


def _sample_centres(
    family: TaskFamily, n: int, min_dist: float, rng: np.random.Generator
) -> np.ndarray:
    span = family.param_high - family.param_low
    for _ in range(10_000):
        u = rng.uniform(size=(n, family.param_dim))
        d = np.linalg.norm(u[:, None] - u[None], axis=2)[np.triu_indices(n, 1)]
        centres = family.param_low + u * span
        if (d >= min_dist).all() and all(family.is_valid(c) for c in centres):
            return centres
    raise ValueError(
        f"could not place {n} cluster centres {min_dist} apart in {family.name}; "
        "lower tasks.min_center_distance"
    )


def _sample_around(
    family: TaskFamily, centre: np.ndarray, n: int, std: float, rng: np.random.Generator
) -> np.ndarray:
    span = family.param_high - family.param_low
    out = []
    while len(out) < n:
        x = np.clip(
            centre + rng.normal(size=family.param_dim) * std * span,
            family.param_low,
            family.param_high,
        )
        if family.is_valid(x):  # e.g. re-sample navigation tasks whose puddles cover the start
            out.append(x)
    return np.array(out)


def build_task_sequence(
    family: TaskFamily,
    *,
    seed: int,
    num_tasks: int,
    cluster_sizes: list[int],
    num_unseen: int,
    cluster_std: float,
    min_center_distance: float,
) -> TaskSequence:
    """Sample clusters, their tasks, the training order, the unseen tasks and the permutation.

    The full sequence of ``sum(cluster_sizes)`` tasks is always drawn; a shorter run
    (``num_tasks`` smaller) takes its first ``num_tasks`` tasks, so a smoke run faces a prefix
    of the very sequence a full run faces.
    """
    total = int(sum(cluster_sizes))
    if not 1 <= num_tasks <= total:
        raise ValueError(f"tasks.num_tasks must be in [1, {total}] (sum of tasks.cluster_sizes)")
    rng = streams.tasks(family.name, seed, "sequence")
    centres = _sample_centres(family, len(cluster_sizes), min_center_distance, rng)
    params, labels = [], []
    for k, size in enumerate(cluster_sizes):
        params.append(_sample_around(family, centres[k], size, cluster_std, rng))
        labels += [k] * size
    params = np.concatenate(params)
    labels = np.array(labels)
    order = rng.permutation(total)
    params, labels = params[order][:num_tasks], labels[order][:num_tasks]

    # Unseen tasks: the same clusters, in proportion to the cluster sizes.
    urng = streams.tasks(family.name, seed, "unseen")
    unseen_labels = urng.choice(
        len(cluster_sizes), size=num_unseen, p=np.asarray(cluster_sizes) / total
    )
    unseen = np.array(
        [_sample_around(family, centres[k], 1, cluster_std, urng)[0] for k in unseen_labels]
    ).reshape(num_unseen, family.param_dim)
    perm = streams.tasks(family.name, seed, "permutation").permutation(family.obs_dim)
    return TaskSequence(params, labels, unseen, unseen_labels, centres, perm)


def sequence_from_config(family: TaskFamily, tasks) -> TaskSequence:
    """The task sequence a run's ``tasks`` config (``cfg.tasks``) names, for ``family``."""
    return build_task_sequence(
        family,
        seed=tasks.seed,
        num_tasks=tasks.num_tasks,
        cluster_sizes=list(tasks.cluster_sizes),
        num_unseen=tasks.num_unseen,
        cluster_std=tasks.cluster_std,
        min_center_distance=tasks.min_center_distance,
    )
