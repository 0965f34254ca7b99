"""The scale of a navigation return under plain and squared distance, and where the straight
walk is blocked: ``python -m analysis reward-scale [--tasks-seed S] [--walks]``.

The paper's text (l.455) calls the navigation reward "the negative squared distance to the
goal"; SPEC §1.2 and the code of the paper's source (LLIRL) use the plain distance. Two
reference policies bracket what a return can be on the tables' sequence, under each reading:
standing still at the start for the whole episode, and walking straight to the goal at full
speed (it ends on arrival). The paper's values sit inside the brackets of the reading its runs
used, at a place that says how well its methods learnt (docs/choices.md).
"""

from __future__ import annotations

import argparse
from types import SimpleNamespace

import numpy as np

from analysis.detection import compose_env_defaults
from dacorl.envs.navigation import (
    CONTROL_COST,
    GOAL_TOLERANCE,
    NavigationDynamics,
    NavigationFamily,
    navigation_step,
)
from dacorl.tasks import sequence_from_config

POLICIES = ("still", "straight")
DISTANCES = ("plain", "squared")


def default_dynamics(
    nav_type: int, tasks_seed: int = 0
) -> tuple[NavigationDynamics, int, np.ndarray]:
    """The dynamics of every task of the sequence a run of ``env=navigation_type<nav_type>
    tasks.seed=<tasks_seed>`` faces by default, the episode horizon, and the tasks' generating
    cluster labels (for this report only)."""
    env = f"navigation_type{nav_type}"
    defaults = compose_env_defaults([env])[env]
    horizon = int(defaults["env"]["horizon"])
    tasks = SimpleNamespace(**{**defaults["tasks"], "seed": tasks_seed})
    seq = sequence_from_config(NavigationFamily(nav_type, horizon), tasks)
    return NavigationDynamics(nav_type, seq.params), horizon, seq.labels


def _walk(dyn: NavigationDynamics, horizon: int, policy: str, distance: str):
    """One episode per task of a reference policy: (returns, final positions)."""
    goals, centres, penalty = dyn.goals, dyn.centres, dyn.penalty
    pos = dyn.start.copy()
    alive = np.ones(len(goals), dtype=bool)
    ret = np.zeros(len(goals))
    for _ in range(horizon):
        actions = np.zeros_like(pos) if policy == "still" else goals - pos
        new, reward, reached = navigation_step(pos, actions, goals, centres, penalty)
        if distance == "squared":
            # swap the distance term only: control cost and puddle penalty stay
            dist = np.linalg.norm(new - goals, axis=1)
            reward = reward + dist - dist**2
        ret += np.where(alive, reward, 0.0)
        pos = np.where(alive[:, None], new, pos)
        alive &= ~reached
    return ret, pos


def reference_returns(nav_type: int, tasks_seed: int = 0) -> dict:
    """``{(policy, distance): mean return over the tasks}`` of :func:`default_dynamics`."""
    dyn, horizon, _ = default_dynamics(nav_type, tasks_seed)
    return {(p, d): float(_walk(dyn, horizon, p, d)[0].mean()) for p in POLICIES for d in DISTANCES}


def straight_walks(nav_type: int, tasks_seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """How far from the start the straight walk to the goal gets on each task before a puddle
    stops it for good, whether it reached the goal instead, and the tasks' cluster labels: the
    geometry behind the Type II flat periods (docs/campaign.md), where a head that learnt to
    walk its cluster's free diagonals met tasks of the same cluster blocked part of the way."""
    dyn, horizon, labels = default_dynamics(nav_type, tasks_seed)
    _, pos = _walk(dyn, horizon, "straight", "plain")
    reached = (np.abs(pos - dyn.goals) < GOAL_TOLERANCE).all(axis=1)
    return np.linalg.norm(pos - dyn.start, axis=1), reached, labels


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m analysis reward-scale", description=__doc__)
    ap.add_argument("--tasks-seed", type=int, default=0, help="the task sequence (default 0)")
    ap.add_argument(
        "--walks",
        action="store_true",
        help="also, per generating cluster, how far the straight walk gets on each task",
    )
    args = ap.parse_args(argv)
    print(f"mean return over the tasks of tasks.seed={args.tasks_seed}, one episode each")
    print("| type | " + " | ".join(f"{p}, {d}" for p in POLICIES for d in DISTANCES) + " |")
    print("|---" * (1 + len(POLICIES) * len(DISTANCES)) + "|")
    for t in (1, 2, 3):
        r = reference_returns(t, args.tasks_seed)
        cells = " | ".join(f"{r[p, d]:.2f}" for p in POLICIES for d in DISTANCES)
        print(f"| {t} | {cells} |")
    print(f"(control cost {CONTROL_COST} x |a|^2 in both; a blocked step does not move)")
    if args.walks:
        for t in (2, 3):
            got, reached, labels = straight_walks(t, args.tasks_seed)
            print(f"\nType {t}: the straight walk per task (period: free, or stopped after d)")
            for k in np.unique(labels):
                walks = ", ".join(
                    f"{p}: " + ("free" if reached[p] else f"{got[p]:.2f}")
                    for p in np.flatnonzero(labels == k)
                )
                print(f"- cluster {k}: {walks}")
    return 0
