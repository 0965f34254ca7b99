"""MuJoCo locomotion: where a training iteration spends its time, measured side by side in one
process (``python -m bench --envs hopper halfcheetah ant``).

:func:`bench_locomotion` times, for ``iterations`` training iterations of a fresh PPO policy:

- (d) ``iteration``: one training iteration as the runner does it, ``dacorl.rollout.collect``
  on an :class:`AugmentedBatch` of 16 episodes plus one PPO update (``collect`` is also
  reported alone);
- (a) ``physics``: ``mj_step`` (and ``mj_rnePostConstraint`` for Ant) of exactly the env steps
  of that iteration, replayed from its initial states and actions (Hopper and Ant episodes end
  early, so the nominal 16 x 100 steps would overstate the work);
- (b) ``policy``: ``policy.act_numpy`` at batch 16 on the iteration's observations, as many
  calls as ``collect`` made;
- (c) ``update``: one PPO update on the iteration's rollout;
- (e) ``sync_vector_env``: gymnasium's own v5 env in a ``SyncVectorEnv`` of 16, acting with an
  equally sized policy for 100 steps (autoreset: always 1,600 env steps).

Also the nominal raw physics of 16 x 100 steps from reset with uniform random actions, no
termination (``physics_full``), for comparison with figures quoted per env step. Medians in ms,
per-env-step figures in microseconds, and ``ratio = iteration / (physics + policy + update)``
(the overhead of the runner's loop over the bare components; target <= 1.25). One torch
thread and one BLAS thread.
"""

from __future__ import annotations

import time

import gymnasium as gym
import mujoco
import numpy as np
import torch
from threadpoolctl import threadpool_limits

from dacorl.algos.ppo import PPO
from dacorl.config import PPOConfig
from dacorl.envs.base import AugmentedBatch
from dacorl.envs.locomotion import LocomotionDynamics, LocomotionFamily, quiet_mujoco
from dacorl.policy import MultiHeadPolicy
from dacorl.rollout import collect

GYM_IDS = {"hopper": "Hopper-v5", "halfcheetah": "HalfCheetah-v5", "ant": "Ant-v5"}
BATCH = 16
#: the timed parts of an iteration (seconds per iteration in the rows, ms in the summary)
TIMED = ("iteration", "collect", "physics", "policy", "update", "physics_full", "sync_vector_env")


def _replay_physics(
    family: LocomotionFamily,
    qpos0: np.ndarray,
    qvel0: np.ndarray,
    actions: np.ndarray,
    mask: np.ndarray,
) -> float:
    """Seconds of mj_step (+ rnePostConstraint) for the masked steps, from the given states."""
    m = family.model
    fs = family.spec.frame_skip
    ant = family.name == "ant"
    datas = [mujoco.MjData(m) for _ in range(len(qpos0))]
    for d, q, v in zip(datas, qpos0, qvel0, strict=True):
        d.qpos[:] = q
        d.qvel[:] = v
        mujoco.mj_forward(m, d)
    ctrl = np.clip(actions, -1.0, 1.0)
    t0 = time.perf_counter()
    for t in range(len(mask)):
        for b in np.flatnonzero(mask[t]):
            d = datas[b]
            d.ctrl[:] = ctrl[t, b]
            mujoco.mj_step(m, d, nstep=fs)
            if ant:
                mujoco.mj_rnePostConstraint(m, d)
    return time.perf_counter() - t0


def _full_physics(family: LocomotionFamily, rng: np.random.Generator, horizon: int = 100) -> float:
    """Seconds of 16 x ``horizon`` mj_step from reset states with uniform random actions."""
    # one MjData per episode (the family's Hopper and HalfCheetah run on mujoco.batch instead)
    dyn = LocomotionDynamics(
        family.name, family.model, np.full((BATCH, 1), family.spec.v_max / 2), rng
    )
    dyn.reset()
    m, fs, ant = family.model, family.spec.frame_skip, family.name == "ant"
    actions = rng.uniform(-1.0, 1.0, size=(horizon, BATCH, family.act_dim))
    t0 = time.perf_counter()
    for t in range(horizon):
        for b, d in enumerate(dyn.datas):
            d.ctrl[:] = actions[t, b]
            mujoco.mj_step(m, d, nstep=fs)
            if ant:
                mujoco.mj_rnePostConstraint(m, d)
    return time.perf_counter() - t0


def _sync_vector_env(env_name: str, rng: np.random.Generator, horizon: int = 100) -> float:
    """Seconds of 100 steps of a 16-env SyncVectorEnv of gymnasium's env, policy included."""
    with quiet_mujoco():  # gymnasium's HalfCheetah XML warns on every compile
        envs = gym.vector.SyncVectorEnv([lambda: gym.make(GYM_IDS[env_name]) for _ in range(BATCH)])
    try:
        obs_dim = envs.single_observation_space.shape[0] + 1  # + the target velocity
        act_dim = envs.single_action_space.shape[0]
        policy = MultiHeadPolicy(obs_dim, act_dim)
        goal = np.full((BATCH, 1), 0.5)
        t0 = time.perf_counter()
        obs, _ = envs.reset(seed=int(rng.integers(2**31)))
        for _ in range(horizon):
            a = policy.act_numpy(np.concatenate([obs, goal], axis=1), 0, rng)
            obs, _, _, _, _ = envs.step(np.clip(a, -1.0, 1.0))
        return time.perf_counter() - t0
    finally:
        envs.close()


def bench_locomotion(env_name: str, iterations: int = 10) -> dict:
    """Medians (ms) of (a)-(e) above over ``iterations`` iterations, per-step us and the ratio."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        # numpy's OpenBLAS too: its spinning threads slow the batch-16 forwards ~10x here
        with threadpool_limits(limits=1):
            return _bench(env_name, iterations)
    finally:
        torch.set_num_threads(threads)


def _bench(env_name: str, iterations: int) -> dict:
    family = LocomotionFamily(env_name)
    rng = np.random.default_rng(0)
    torch.manual_seed(0)
    policy = MultiHeadPolicy(family.obs_dim, family.act_dim)
    algo = PPO(PPOConfig(name="ppo"), policy)
    perm = rng.permutation(family.obs_dim)
    env = AugmentedBatch(family, np.full((BATCH, 1), family.spec.v_max / 2), perm, rng)

    starts = _record_starts(env)

    def act(o):
        return policy.act_numpy(o, 0, rng)

    rows: dict[str, list[float]] = {k: [] for k in (*TIMED, "steps", "calls")}
    collect(env, act, family.horizon)  # warm-up (allocations, first-call costs)
    algo.update(collect(env, act, family.horizon), 0)
    starts.clear()
    for i in range(iterations):
        _iteration(env_name, family, env, act, policy, algo, rng, starts, i, rows)

    return _summary(env_name, iterations, family.horizon, rows)


def _record_starts(env: AugmentedBatch) -> list[tuple[np.ndarray, np.ndarray]]:
    """Snapshot each iteration's initial states so its physics can be replayed exactly: the
    list the env's resets append (qpos, qvel) to from now on."""
    starts: list[tuple[np.ndarray, np.ndarray]] = []
    dyn_reset = env.dynamics.reset

    def reset_and_record():
        raw = dyn_reset()
        starts.append((env.dynamics.qpos.copy(), env.dynamics.qvel.copy()))
        return raw

    env.dynamics.reset = reset_and_record
    return starts


def _iteration(
    env_name: str,
    family: LocomotionFamily,
    env: AugmentedBatch,
    act,
    policy: MultiHeadPolicy,
    algo: PPO,
    rng: np.random.Generator,
    starts: list[tuple[np.ndarray, np.ndarray]],
    i: int,
    rows: dict[str, list[float]],
) -> None:
    """One measured iteration (the runner's, then its parts alone), appended to ``rows``;
    ``starts[i]``: its initial states (recorded by its collection)."""
    # (d) the runner's iteration: collect + update
    t0 = time.perf_counter()
    ro = collect(env, act, family.horizon)
    t1 = time.perf_counter()
    algo.update(ro, 0)
    t2 = time.perf_counter()
    rows["collect"].append(t1 - t0)
    rows["iteration"].append(t2 - t0)
    rows["steps"].append(ro.num_steps)
    rows["calls"].append(len(ro.mask))
    # (a) the same env steps, physics alone
    qpos0, qvel0 = starts[i]
    rows["physics"].append(_replay_physics(family, qpos0, qvel0, ro.actions, ro.mask))
    # (b) the same policy forwards
    t0 = time.perf_counter()
    for t in range(len(ro.mask)):
        policy.act_numpy(ro.obs[t], 0, rng)
    rows["policy"].append(time.perf_counter() - t0)
    # (c) one PPO update on the same states
    t0 = time.perf_counter()
    algo.update(ro, 0)
    rows["update"].append(time.perf_counter() - t0)
    rows["physics_full"].append(_full_physics(family, rng, family.horizon))
    # (e) gymnasium's vector env for comparison
    rows["sync_vector_env"].append(_sync_vector_env(env_name, rng, family.horizon))


def _summary(env_name: str, iterations: int, horizon: int, rows: dict[str, list[float]]) -> dict:
    """The medians of the per-iteration ``rows`` (seconds) in ms, per-step us and the ratio."""
    med = {k: float(np.median(v)) for k, v in rows.items()}
    ms = {k: med[k] * 1e3 for k in TIMED}
    steps = med["steps"]
    # per-iteration ratios first, then their median: robust to a noisy neighbour on the machine
    ratios = [
        rows["iteration"][i] / (rows["physics"][i] + rows["policy"][i] + rows["update"][i])
        for i in range(iterations)
    ]
    full_steps = BATCH * horizon
    return {
        "env": env_name,
        "iterations": iterations,
        "steps_per_iteration": steps,
        **{f"{k}_ms": v for k, v in ms.items()},
        "ratio": float(np.median(ratios)),
        "physics_us_per_step": 1e3 * ms["physics"] / steps,
        "collect_us_per_step": 1e3 * ms["collect"] / steps,
        "iteration_us_per_step": 1e3 * ms["iteration"] / steps,
        "physics_full_us_per_step": 1e3 * ms["physics_full"] / full_steps,
        "sync_vector_env_us_per_step": 1e3 * ms["sync_vector_env"] / full_steps,
    }
