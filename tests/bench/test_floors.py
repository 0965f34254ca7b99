"""bench.floors and bench.mujoco_floors: the independent floors do the env's work, and the
benchmark reports an iteration and a test against them."""

import numpy as np
import pytest

from bench.floors import IterationFloor, TestFloor, _Sim
from bench.mujoco_floors import bench_floors, print_floors
from dacorl.envs.locomotion import LocomotionDynamics, LocomotionFamily


@pytest.mark.parametrize("name", ["hopper", "halfcheetah", "ant"])
def test_the_floor_observes_what_the_env_observes(name):
    fam, sim = LocomotionFamily(name), _Sim(name)
    dyn = LocomotionDynamics(name, fam.model, np.full((2, 1), 0.3), np.random.default_rng(0))
    dyn.reset()
    rng = np.random.default_rng(1)
    for _ in range(3):
        obs, _, _ = dyn.step(rng.uniform(-1, 1, (2, fam.act_dim)), np.ones(2, dtype=bool))
    for b, d in enumerate(dyn.datas):
        out = np.empty(sim.raw_dim)
        x, ok = sim.read(d, out)
        assert np.array_equal(out, obs[b]) and x == dyn.x[b] and ok != dyn.terminated()[b]


def test_floors_run_the_protocol_sizes(one_thread):
    it = IterationFloor("halfcheetah").run()
    assert it["steps"] == 16 * 100  # HalfCheetah never ends early
    assert set(it) == {"physics", "forwards", "glue", "update", "total", "steps", "physics_c"}
    assert it["total"] >= it["physics"] + it["forwards"] + it["update"]
    test = TestFloor("halfcheetah", np.array([0.5, 1.5, 1.0]), np.array([1, 0, 1]), 2, 2).run()
    assert test["steps"] == 3 * 2 * 100


def test_bench_reports_a_test_against_its_physics_floor(capsys):
    r = bench_floors("halfcheetah", repeats=1, tasks=3, episodes=2, heads=2)
    for k in ("iteration/floor", "iteration/parts", "test/physics", "test/physics_c"):
        assert 0 < r["ratios"][k] < 10, k
    print_floors(r)
    assert "x its physics floor" in capsys.readouterr().out
