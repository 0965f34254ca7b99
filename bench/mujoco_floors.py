"""A MuJoCo training iteration and a test against their independent floors (bench.floors),
measured side by side in one process, interleaved (``python -m bench --mujoco``).

Per repeat, in this order: the floor iteration, dacorl's iteration, the floor test, dacorl's
test. dacorl's iteration is the runner's: ``collect`` on an :class:`AugmentedBatch` of 16
episodes acting through a Naive method (``ComposedMethod`` with PPO, ``conf/algo/ppo.yaml``),
then ``method.update``; its test is :func:`dacorl.evaluation.evaluate` on ``tasks`` target
velocities x ``episodes`` episodes, each task acting with one of ``heads`` heads. Medians (ms)
of each section, and medians of the per-repeat ratios:

- ``iteration / floor``: against the floor script's whole time;
- ``iteration / parts``: against the floor's physics + forwards + update alone (no glue);
- ``test / physics``: a test against the floor test's raw ``mj_step`` physics (the issue's
  "physics floor"); ``test / physics_c`` against the same steps in one ``mujoco.rollout`` call;
  ``test / physics+forwards`` against physics and the forwards of the selected heads.

Per-step figures divide by each job's own env steps (HalfCheetah: always 16 x 100 and
tasks x episodes x 100; Hopper and Ant episodes end early, their ratios are per env step).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import torch

import dacorl.evaluation
from bench.floors import IterationFloor, TestFloor
from dacorl.config import PPOConfig
from dacorl.context import SingleContext
from dacorl.envs.base import AugmentedBatch
from dacorl.envs.locomotion import SPECS, LocomotionFamily
from dacorl.evaluation import evaluate
from dacorl.methods.compose import ComposedMethod
from dacorl.methods.contexts import FeatureContexts
from dacorl.methods.layouts import SharedHeads
from dacorl.policy import MultiHeadPolicy
from dacorl.rollout import collect
from dacorl.threads import use_one_thread


class _Heads:
    """What :func:`evaluate` calls on a method: the selected heads' actions."""

    def __init__(self, policy: MultiHeadPolicy):
        self.policy = policy

    def act_selected(self, obs, keys, rng, deterministic):
        return self.policy.act_numpy(obs, keys, rng, deterministic)


def _naive(family: LocomotionFamily, rng: np.random.Generator) -> ComposedMethod:
    layout = SharedHeads(
        family.obs_dim,
        family.act_dim,
        PPOConfig(name="ppo"),
        mode="single",
        head_init="nearest_head",
        rng=rng,
    )
    m = ComposedMethod("naive", FeatureContexts(SingleContext()), layout, [], rng=rng)
    m.start_period(0, None, 0)
    return m


@contextmanager
def _patched(module, name: str, value) -> Iterator[None]:
    old = getattr(module, name)
    setattr(module, name, value)
    try:
        yield
    finally:
        setattr(module, name, old)


def _timed(f) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = f()
    return time.perf_counter() - t0, out


def bench_floors(
    env_name: str = "halfcheetah",
    repeats: int = 5,
    tasks: int = 50,
    episodes: int = 10,
    heads: int = 4,
    test: bool = True,
) -> dict:
    """Medians (ms) and ratios of the jobs above over ``repeats`` interleaved rounds."""
    use_one_thread()
    torch.manual_seed(0)
    family = LocomotionFamily(env_name)
    rng = np.random.default_rng(0)
    perm = rng.permutation(family.obs_dim)
    env = AugmentedBatch(family, np.full((16, 1), SPECS[env_name].v_max / 2), perm, rng)
    method = _naive(family, rng)
    goals = rng.uniform(0, SPECS[env_name].v_max, tasks)
    keys = rng.integers(0, heads, tasks)
    test_policy = MultiHeadPolicy(family.obs_dim, family.act_dim, num_heads=heads)
    shim = _Heads(test_policy)
    floor_it, floor_test = (
        IterationFloor(env_name),
        TestFloor(env_name, goals, keys, episodes, heads),
    )

    def iteration():
        ro = collect(env, lambda o: method.act(o, rng), family.horizon)
        method.update(ro)
        return ro.num_steps

    def dacorl_test():
        evaluate(shim, family, goals[:, None], perm, keys, episodes, rng)
        return steps_of_last_collect[0]

    steps_of_last_collect = [0]

    def counted_collect(*args, **kwargs):  # the env steps of a test (Hopper, Ant end early)
        ro = collect(*args, **kwargs)
        steps_of_last_collect[0] = ro.num_steps
        return ro

    rows: dict[str, list[float]] = {}

    def add(prefix: str, d: dict) -> None:
        for k, v in d.items():
            rows.setdefault(f"{prefix}_{k}", []).append(float(v))

    iteration(), floor_it.run(replay=False)  # warm-up
    for _ in range(repeats):
        add("floor_iteration", floor_it.run())
        t, steps = _timed(iteration)
        add("iteration", {"total": t, "steps": steps})
        if test:
            add("floor_test", floor_test.run())
            with _patched(dacorl.evaluation, "collect", counted_collect):
                t, steps = _timed(dacorl_test)
            add("test", {"total": t, "steps": steps})
    return _summary(
        env_name, repeats, rows, dict(tasks=tasks, episodes=episodes, heads=heads, test=test)
    )


def _summary(env_name: str, repeats: int, rows: dict[str, list[float]], setting: dict) -> dict:
    def ratio(num: str, *den: str) -> float:
        # per env step: Hopper and Ant episodes of the floor and of dacorl end at other steps
        n = np.array(rows[f"{num}_total"]) / np.array(rows[f"{num}_steps"])
        fl = num if num.startswith("floor") else f"floor_{num}"
        d = sum(np.array(rows[f"{fl}_{k}"]) for k in den) / np.array(rows[f"{fl}_steps"])
        return float(np.median(n / d))

    med = {k: statistics.median(v) * (1 if k.endswith("steps") else 1e3) for k, v in rows.items()}
    q = {
        "iteration/floor": ratio("iteration", "total"),
        "iteration/parts": ratio("iteration", "physics", "forwards", "update"),
        "floor_iteration/parts": ratio("floor_iteration", "physics", "forwards", "update"),
    }
    if setting["test"]:
        q.update(
            {
                "test/physics": ratio("test", "physics"),
                "test/physics+forwards": ratio("test", "physics", "forwards"),
                "floor_test/physics": ratio("floor_test", "physics"),
            }
        )
    if "floor_iteration_physics_c" in rows:  # HalfCheetah: its replay is exact
        q["iteration/parts_c"] = ratio("iteration", "physics_c", "forwards", "update")
        q["floor_physics/physics_c"] = float(
            np.median(np.array(rows["floor_iteration_physics"]) / rows["floor_iteration_physics_c"])
        )
        if setting["test"]:
            q["test/physics_c"] = ratio("test", "physics_c")
    return {"env": env_name, "repeats": repeats, **setting, "median_ms": med, "ratios": q}


def print_floors(r: dict) -> None:
    """The lines of one :func:`bench_floors` result."""
    m, q = r["median_ms"], r["ratios"]

    def c(job: str) -> str:  # the mujoco.rollout replay, where exact (HalfCheetah)
        k = f"floor_{job}_physics_c"
        return f"; one mujoco.rollout call {m[k]:.1f}" if k in m else ""

    per_step = "" if r["env"] == "halfcheetah" else ", per env step"
    print(
        f"{r['env']} against its independent floors (medians of {r['repeats']}, ms; "
        f"ratios per repeat{per_step})"
    )
    print(
        f"  iteration {m['iteration_total']:.1f} ({m['iteration_steps']:.0f} steps); floor "
        f"{m['floor_iteration_total']:.1f} ({m['floor_iteration_steps']:.0f} steps: physics "
        f"{m['floor_iteration_physics']:.1f}, forwards {m['floor_iteration_forwards']:.1f}, "
        f"update {m['floor_iteration_update']:.1f}, glue {m['floor_iteration_glue']:.1f}"
        f"{c('iteration')})"
    )
    line = f"    {q['iteration/floor']:.2f}x floor, {q['iteration/parts']:.2f}x its parts"
    if "iteration/parts_c" in q:
        line += f", {q['iteration/parts_c']:.2f}x its parts with the rollout's physics"
    print(line)
    if not r["test"]:
        return
    print(
        f"  test ({r['tasks']} tasks x {r['episodes']} episodes, {r['heads']} heads) "
        f"{m['test_total']:.1f} ({m['test_steps']:.0f} steps); floor physics "
        f"{m['floor_test_physics']:.1f} ({m['floor_test_steps']:.0f} steps; forwards "
        f"{m['floor_test_forwards']:.1f}, glue {m['floor_test_glue']:.1f}{c('test')})"
    )
    line = (
        f"    {q['test/physics']:.2f}x its physics floor, {q['test/physics+forwards']:.2f}x "
        "physics + forwards"
    )
    if "test/physics_c" in q:
        line += f", {q['test/physics_c']:.2f}x the rollout's physics"
    print(line)
