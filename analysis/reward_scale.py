"""The scale of a navigation return under plain and squared distance:
``python -m analysis reward-scale [--tasks-seed S]``.

The paper's text (l.455) calls the navigation reward "the negative squared distance to the
goal"; SPEC §1.2 and the code of the paper's source (LLIRL) use the plain distance. Two
reference policies bracket what a return can be on the tables' sequence, under each reading:
standing still at the start for the whole episode, and walking straight to the goal at full
speed (it ends on arrival). The paper's values sit inside the brackets of the reading its runs
used, at a place that says how well its methods learnt (docs/choices.md).
"""

from __future__ import annotations

import argparse

import numpy as np

from analysis.detection import compose_env_defaults
from dacorl.envs.navigation import (
    CONTROL_COST,
    NavigationDynamics,
    NavigationFamily,
    navigation_step,
)
from dacorl.tasks import build_task_sequence

POLICIES = ("still", "straight")
DISTANCES = ("plain", "squared")


def default_dynamics(nav_type: int, tasks_seed: int = 0) -> tuple[NavigationDynamics, int]:
    """The dynamics of every task of the sequence a run of ``env=navigation_type<nav_type>
    tasks.seed=<tasks_seed>`` faces by default, and the episode horizon."""
    env = f"navigation_type{nav_type}"
    defaults = compose_env_defaults([env])[env]
    tasks, horizon = defaults["tasks"], int(defaults["env"]["horizon"])
    seq = build_task_sequence(
        NavigationFamily(nav_type, horizon),
        seed=tasks_seed,
        num_tasks=tasks["num_tasks"],
        cluster_sizes=list(tasks["cluster_sizes"]),
        num_unseen=tasks["num_unseen"],
        cluster_std=tasks["cluster_std"],
        min_center_distance=tasks["min_center_distance"],
    )
    return NavigationDynamics(nav_type, seq.params), horizon


def reference_returns(nav_type: int, tasks_seed: int = 0) -> dict:
    """``{(policy, distance): mean return over the tasks}`` of :func:`default_dynamics`."""
    dyn, horizon = default_dynamics(nav_type, tasks_seed)
    goals, centres, penalty = dyn.goals, dyn.centres, dyn.penalty
    out = {}
    for policy in POLICIES:
        for distance in DISTANCES:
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
            out[(policy, distance)] = float(ret.mean())
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m analysis reward-scale", description=__doc__)
    ap.add_argument("--tasks-seed", type=int, default=0, help="the task sequence (default 0)")
    args = ap.parse_args(argv)
    print(f"mean return over the tasks of tasks.seed={args.tasks_seed}, one episode each")
    print("| type | " + " | ".join(f"{p}, {d}" for p in POLICIES for d in DISTANCES) + " |")
    print("|---" * (1 + len(POLICIES) * len(DISTANCES)) + "|")
    for t in (1, 2, 3):
        r = reference_returns(t, args.tasks_seed)
        cells = " | ".join(f"{r[p, d]:.2f}" for p in POLICIES for d in DISTANCES)
        print(f"| {t} | {cells} |")
    print(f"(control cost {CONTROL_COST} x |a|^2 in both; a blocked step does not move)")
    return 0
