"""Independent floors of a MuJoCo training iteration and of a test, written from scratch.

Nothing here calls dacorl's env, rollout, policy or PPO code: the floors read only what the env
is (the model XML gymnasium ships, the frame skip and the reset noise of
``dacorl.envs.locomotion.SPECS``) and do the same work with the raw MuJoCo API, numpy and torch.

- :func:`iteration_floor`: one PPO training iteration, closed loop: 16 ``MjData`` reset as
  gymnasium's v5 envs; 100 times a batched policy forward (numpy float32 MLP obs -> 200 -> 200
  -> act and Gaussian noise at batch 16), then ``d.ctrl[:] = clip(a)``;
  ``mujoco.mj_step(m, d, nstep=frame_skip)`` for each env (``mj_rnePostConstraint`` too for
  Ant), then the observations read from each ``MjData``; then the PPO update of
  ``conf/algo/ppo.yaml`` on the 1,600 states (returns, LLIRL's linear baseline by ridge normal
  equations, normalised advantages, 5 full-batch Adam epochs of the clipped surrogate with the
  gradient norm clipped to 1). Hopper and Ant episodes end when gymnasium's health checks fail.
- :func:`test_floor`: one test, closed loop: ``episodes`` episodes of each task (a target
  velocity) as one batch of ``MjData``, 100 steps (fewer for ended episodes), the forward of
  the head selected for each task's rows (rows sorted by head, one matmul slice per head).

Both return seconds per section: ``physics`` (the ``mj_step`` loop with its ``ctrl`` writes:
"raw mj_step physics"), ``forwards``, ``glue`` (reading observations, rewards, buffers),
``update`` (iteration only) and ``total`` (the whole script), plus ``physics_c``: the same
env steps replayed afterwards from the same initial states and controls by one
``mujoco.rollout.rollout`` call, the physics with no Python in it at all (HalfCheetah never
terminates, so its replay is exact; for Hopper and Ant episodes the replay runs every episode
the full length: it is measured for HalfCheetah only), and ``steps``.
"""

from __future__ import annotations

import os
import time

import mujoco
import numpy as np
import torch
from mujoco import rollout as mj_rollout

from dacorl.envs.locomotion import ASSETS, SPECS, quiet_mujoco

HIDDEN = 200


class _Sim:
    """The env's model and what its observation, reward and termination read, written anew."""

    def __init__(self, name: str):
        s = SPECS[name]
        with quiet_mujoco():
            self.m = mujoco.MjModel.from_xml_path(os.path.join(ASSETS, s.xml))
        self.name, self.fs, self.noise, self.gauss = (
            name,
            s.frame_skip,
            s.reset_noise,
            s.gaussian_qvel_noise,
        )
        self.alive, self.weight, self.raw_dim = s.alive_bonus, s.velocity_weight, s.raw_obs_dim
        self.torso = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_BODY, "torso")
        self.dt = self.m.opt.timestep * self.fs

    def reset(self, n: int, rng: np.random.Generator) -> list[mujoco.MjData]:
        m, k = self.m, self.noise
        datas = [mujoco.MjData(m) for _ in range(n)]
        for d in datas:
            d.qpos[:] = m.qpos0 + rng.uniform(-k, k, m.nq)
            d.qvel[:] = k * rng.standard_normal(m.nv) if self.gauss else rng.uniform(-k, k, m.nv)
            mujoco.mj_forward(m, d)
        return datas

    def read(self, d: mujoco.MjData, out: np.ndarray) -> tuple[float, bool]:
        """Write the raw observation into ``out``; return the forward position and health."""
        q, v = d.qpos, d.qvel
        if self.name == "hopper":
            out[:5], out[5:11] = q[1:], np.clip(v, -10, 10)
            ok = (
                (np.abs(q[2:]) < 100).all()
                and (np.abs(v) < 100).all()
                and q[1] > 0.7
                and abs(q[2]) < 0.2
            )
            return q[0], bool(ok)
        if self.name == "halfcheetah":
            out[:8], out[8:17], out[17:20] = q[1:], v, d.xpos[self.torso]
            return q[0], True
        out[:13], out[13:27], out[27:111] = q[2:], v, np.clip(d.cfrc_ext.ravel(), -1, 1)
        ok = 0.2 <= q[2] <= 1.0 and np.isfinite(q).all() and np.isfinite(v).all()
        return d.xpos[self.torso, 0], bool(ok)

    def state(self, datas: list[mujoco.MjData]) -> np.ndarray:
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        st = np.empty((len(datas), mujoco.mj_stateSize(self.m, spec)))
        for d, row in zip(datas, st, strict=True):
            mujoco.mj_getState(self.m, d, row, spec)
        return st


def _mlp(obs_dim: int, act_dim: int, heads: int = 1) -> tuple[torch.nn.Module, list]:
    """A torch network (trunk + ``heads`` heads, log-stds) and numpy views of its weights."""
    net = torch.nn.ModuleDict({"trunk": torch.nn.Linear(obs_dim, HIDDEN)})
    for k in range(heads):
        net[f"fc{k}"] = torch.nn.Linear(HIDDEN, HIDDEN)
        net[f"out{k}"] = torch.nn.Linear(HIDDEN, act_dim)
    net.log_std = torch.nn.Parameter(torch.zeros(heads, act_dim))

    def view(lin):
        return lin.weight.detach().numpy().T, lin.bias.detach().numpy()

    ws = [
        view(net["trunk"]),
        *[(*view(net[f"fc{k}"]), *view(net[f"out{k}"])) for k in range(heads)],
        net.log_std.detach().numpy(),
    ]
    return net, ws


def _forward(
    ws: list, obs: np.ndarray, cuts: list[tuple[int, slice]], rng: np.random.Generator
) -> np.ndarray:
    (tw, tb), heads, log_std = ws[0], ws[1:-1], ws[-1]
    h = np.maximum(obs.astype(np.float32) @ tw + tb, 0)
    mean = np.empty((len(obs), log_std.shape[1]), np.float32)
    std = np.empty_like(mean)
    for k, rows in cuts:
        w1, b1, w2, b2 = heads[k]
        mean[rows] = np.maximum(h[rows] @ w1 + b1, 0) @ w2 + b2
        std[rows] = np.exp(log_std[k])
    return mean + std * rng.standard_normal(mean.shape)


def _episodes(
    sim: _Sim,
    goals: np.ndarray,
    ws: list,
    cuts: list,
    rng: np.random.Generator,
    record: bool,
    horizon: int = 100,
) -> dict:
    """Closed-loop episodes, one per goal: section timings, and the buffers if ``record``."""
    t_start = time.perf_counter()
    n, m, dim = len(goals), sim.m, sim.raw_dim + 1
    datas = sim.reset(n, rng)
    t_s = time.perf_counter()
    state0 = sim.state(datas)  # for physics_c only: not part of the floor's time
    t_start += time.perf_counter() - t_s
    obs, x = np.empty((n, dim)), np.empty(n)
    obs[:, -1] = goals
    for b, d in enumerate(datas):
        x[b] = sim.read(d, obs[b])[0]
    alive = np.ones(n, bool)
    obs_buf, act_buf = np.zeros((horizon, n, dim)), np.zeros((horizon, n, m.nu))
    rew, mask = np.zeros((horizon, n)), np.zeros((horizon, n), bool)
    t_phys = t_fwd = 0.0
    steps = 0
    for t in range(horizon):
        t0 = time.perf_counter()
        a = _forward(ws, obs, cuts, rng)
        t1 = time.perf_counter()
        ctrl = np.clip(a, -1, 1)
        live = np.flatnonzero(alive)
        _step(sim, datas, ctrl, live)
        t2 = time.perf_counter()
        t_phys, t_fwd = t_phys + t2 - t1, t_fwd + t1 - t0
        if record:
            obs_buf[t] = obs
        act_buf[t] = a  # also what physics_c replays
        mask[t] = alive
        steps += len(live)
        for b in live:
            x_new, ok = sim.read(datas[b], obs[b])
            rew[t, b] = sim.alive - sim.weight * abs((x_new - x[b]) / sim.dt - goals[b])
            x[b] = x_new
            alive[b] = ok
        if not alive.any():
            break
    total = time.perf_counter() - t_start
    return {
        "physics": t_phys,
        "forwards": t_fwd,
        "total": total,
        "steps": steps,
        "glue": total - t_phys - t_fwd,
        "obs": obs_buf[: t + 1],
        "act": act_buf[: t + 1],
        "rew": rew[: t + 1],
        "mask": mask[: t + 1],
        "state0": state0,
    }


def _step(sim: _Sim, datas: list, ctrl: np.ndarray, live: np.ndarray) -> None:
    """One control step of the live episodes: ``frame_skip`` physics steps each."""
    m, fs = sim.m, sim.fs
    for b in live:
        d = datas[b]
        d.ctrl[:] = ctrl[b]
        mujoco.mj_step(m, d, nstep=fs)
        if sim.name == "ant":
            mujoco.mj_rnePostConstraint(m, d)


def _physics_c(sim: _Sim, state0: np.ndarray, actions: np.ndarray) -> float:
    """Seconds of one ``mujoco.rollout`` call replaying the controls (each repeated frame_skip
    times) from the initial states: the episodes' physics with no Python per step."""
    ctrl = np.repeat(np.clip(actions, -1, 1).transpose(1, 0, 2), sim.fs, axis=1)
    data = mujoco.MjData(sim.m)
    t0 = time.perf_counter()
    mj_rollout.rollout(sim.m, data, state0, np.ascontiguousarray(ctrl))
    return time.perf_counter() - t0


class IterationFloor:
    """One PPO iteration of ``name`` done the plain way (module doc); call :meth:`run`."""

    def __init__(self, name: str, batch: int = 16, seed: int = 0):
        self.sim = _Sim(name)
        self.rng = np.random.default_rng(seed)
        self.goals = np.full(batch, SPECS[name].v_max / 2)
        self.net, self.ws = _mlp(self.sim.raw_dim + 1, self.sim.m.nu)
        self.opt = torch.optim.Adam(self.net.parameters(), lr=1e-3)
        self.cuts = [(0, slice(None))]

    def run(self, replay: bool = True) -> dict:
        t0 = time.perf_counter()
        ep = _episodes(self.sim, self.goals, self.ws, self.cuts, self.rng, record=True)
        t1 = time.perf_counter()
        self._update(ep["obs"], ep["act"], ep["rew"], ep["mask"])
        t2 = time.perf_counter()
        out = {k: ep[k] for k in ("physics", "forwards", "glue", "steps")}
        out.update(update=t2 - t1, total=t2 - t0)
        if replay and self.sim.name == "halfcheetah":  # an exact replay only if none ends
            out["physics_c"] = _physics_c(self.sim, ep["state0"], ep["act"])
        return out

    def _update(self, obs: np.ndarray, act: np.ndarray, rew: np.ndarray, mask: np.ndarray) -> None:
        h, n, _ = obs.shape
        g, acc = np.zeros((h, n)), np.zeros(n)
        for t in range(h - 1, -1, -1):  # discounted returns (gamma 0.95)
            acc = rew[t] + 0.95 * acc
            g[t] = acc
        s, gm = obs[mask], g[mask]
        tt = np.nonzero(mask)[0][:, None] / 100.0
        feats = np.hstack([s, s * s, tt, tt**2, tt**3, np.ones_like(tt)])
        w = np.linalg.solve(feats.T @ feats + 1e-5 * np.eye(feats.shape[1]), feats.T @ gm)
        adv = gm - feats @ w  # lambda = 1: A = G - V
        adv = torch.from_numpy(((adv - adv.mean()) / (adv.std() + 1e-8)).astype(np.float32))
        x = torch.from_numpy(s.astype(np.float32))
        a = torch.from_numpy(act[mask].astype(np.float32))
        with torch.no_grad():
            old = self._log_prob(x, a)
        for _ in range(5):
            ratio = torch.exp(self._log_prob(x, a) - old)
            loss = -torch.min(ratio * adv, ratio.clamp(0.8, 1.2) * adv).mean()
            self.opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(self.net.parameters(), 1.0)
            self.opt.step()

    def _log_prob(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        net = self.net
        z = torch.relu(net["fc0"](torch.relu(net["trunk"](x))))
        log_std = net.log_std[0]
        u = (a - net["out0"](z)) * torch.exp(-log_std)
        return -0.5 * (u * u).sum(-1) - log_std.sum()


class TestFloor:
    """One test of ``name``: ``episodes`` episodes of each of the ``goals``, task i acting
    with head ``keys[i]`` of a ``heads``-head network; call :meth:`run`."""

    __test__ = False  # not a pytest class

    def __init__(
        self,
        name: str,
        goals: np.ndarray,
        keys: np.ndarray,
        episodes: int,
        heads: int,
        seed: int = 0,
    ):
        self.sim = _Sim(name)
        self.rng = np.random.default_rng(seed)
        order = np.argsort(keys, kind="stable")
        self.goals = np.repeat(np.asarray(goals, float)[order], episodes)
        rows = np.repeat(np.asarray(keys)[order], episodes)
        cuts = [0, *(np.flatnonzero(rows[1:] != rows[:-1]) + 1), len(rows)]
        self.cuts = [(int(rows[a]), slice(a, b)) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]
        self.net, self.ws = _mlp(self.sim.raw_dim + 1, self.sim.m.nu, heads)

    def run(self, replay: bool = True) -> dict:
        ep = _episodes(self.sim, self.goals, self.ws, self.cuts, self.rng, record=False)
        out = {k: ep[k] for k in ("physics", "forwards", "glue", "total", "steps")}
        if replay and self.sim.name == "halfcheetah":
            out["physics_c"] = _physics_c(self.sim, ep["state0"], ep["act"])
        return out
