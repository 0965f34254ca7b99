"""Navigation: a whole training iteration against the network math it cannot avoid, measured
side by side in one process with one torch thread (``python -m bench --envs navigation_type1``).

For each env it times, interleaved round-robin so machine noise hits all alike (medians):

- ``floor``: the network math of one REINFORCE iteration done lean, nothing else: 100 batched
  policy forwards + Gaussian noise at batch 16, then one torch update (forward, backward, SGD)
  over the 1,600 states; ``floor_k2`` / ``floor_k5`` add the distillation's network math
  (student and teacher forwards over 256 states for 2 / 5 heads, the student's backward);
- ``naive``, ``dacorl_k1``, ``dacorl_k5``: one whole training iteration as the runner does it
  (batched env rollout with recording, return-to-go, update; DaCoRL with distillation over
  1 or 5 heads);
- ``gym_loop``: the same iteration through 16 gymnasium envs stepped one by one with a torch
  forward per step, the per-env-object style of the reference code, for scale.
"""

from __future__ import annotations

import copy
import statistics
import time
from collections.abc import Callable
from dataclasses import asdict

import gymnasium as gym
import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from dacorl.build import build_setup
from dacorl.config import AlgoConfig, EnvConfig, TasksConfig
from dacorl.context import CRPContextDetector, SingleContext
from dacorl.envs import AugmentedBatch
from dacorl.envs.navigation import NavigationFamily
from dacorl.methods.compose import ComposedMethod
from dacorl.methods.contexts import FeatureContexts
from dacorl.methods.guards import Distillation
from dacorl.methods.layouts import SharedHeads
from dacorl.policy import MultiHeadPolicy, gaussian_kl, gaussian_log_prob
from dacorl.rollout import collect
from dacorl.threads import use_one_thread


def _cfg(method: str) -> DictConfig:
    return OmegaConf.create(
        {
            "method": {
                "name": method,
                "kd_lambda": 1.0,
                "distill_current_head": False,
                "distill_states": 256,
            },
            "algo": OmegaConf.structured(AlgoConfig(name="reinforce")),
            "head_init": {"name": "nearest_head"},
        }
    )


def _floor_iteration(
    policy: MultiHeadPolicy,
    opt: torch.optim.Optimizer,
    obs_dim: int,
    rng: np.random.Generator,
    teacher: MultiHeadPolicy | None = None,
) -> None:
    obs = rng.normal(size=(16, obs_dim)).astype(np.float32)
    states, acts = np.empty((100, 16, obs_dim), np.float32), np.empty((100, 16, 2), np.float32)
    for t in range(100):
        a = policy.act_numpy(obs, 0, rng)
        states[t], acts[t] = obs, a
    s = torch.from_numpy(states.reshape(-1, obs_dim))
    a = torch.from_numpy(acts.reshape(-1, 2))
    g = torch.from_numpy(rng.normal(size=1600).astype(np.float32))
    loss = -(policy.log_prob(s, a, 0) * g).mean()
    if teacher is not None:  # the distillation's own network math, written plainly
        sub = s[:256]
        h = torch.relu(policy.trunk(sub))
        with torch.no_grad():
            ht = torch.relu(teacher.trunk(sub))
        for k in range(policy.num_heads):
            mean = policy.heads[k](h)
            with torch.no_grad():
                t_mean = teacher.heads[k](ht)
            loss = (
                loss
                + gaussian_kl(
                    mean, policy.heads[k].log_std, t_mean, teacher.heads[k].log_std
                ).mean()
            )
    opt.zero_grad()
    loss.backward()
    torch.nn.utils.clip_grad_norm_(policy.parameters(), 1.0)
    opt.step()


def _method(
    name: str, family: NavigationFamily, heads: int, rng: np.random.Generator
) -> ComposedMethod:
    cfg = _cfg(name)
    mode = "single" if name == "naive" else "expandable"
    layout = SharedHeads(
        family.obs_dim, family.act_dim, cfg.algo, mode=mode, head_init="nearest_head", rng=rng
    )
    if name == "naive":
        m = ComposedMethod("naive", FeatureContexts(SingleContext()), layout, [], rng=rng)
        m.start_period(0, None, 0)
        return m
    det = CRPContextDetector(alpha=1e9, sigma=1e-3)  # every task its own context
    guard = Distillation(
        cfg.method.kd_lambda,
        states=cfg.method.distill_states,
        current_head=cfg.method.distill_current_head,
        rng=rng,
    )
    m = ComposedMethod("dacorl", FeatureContexts(det), layout, [guard], rng=rng)

    class _X:  # a one-task exploration stand-in: only the feature is read
        def __init__(self, k):
            self.features = np.full((1, family.obs_dim), float(k))

    for k in range(heads):
        m.start_period(k, _X(k), 0)
    return m


def _gym_loop(
    policy: MultiHeadPolicy,
    opt: torch.optim.Optimizer,
    nav_type: int,
    task: np.ndarray,
    rng: np.random.Generator,
) -> None:
    envs = [gym.make("dacorl/Navigation-v0", nav_type=nav_type, task=task) for _ in range(16)]
    obs_l, act_l, rew_l = [], [], []
    for env in envs:
        o, _ = env.reset()
        for _ in range(100):
            x = torch.as_tensor(np.concatenate([o, task]), dtype=torch.float32)[None]
            with torch.no_grad():
                mean, log_std = policy.dist_params(x, 0)
                a = (mean + log_std.exp() * torch.randn_like(mean))[0].numpy()
            obs_l.append(x[0])
            act_l.append(a)
            o, r, term, trunc, _ = env.step(a)
            rew_l.append(r)
            if term or trunc:
                break
    s = torch.stack(obs_l)
    a = torch.as_tensor(np.array(act_l))
    g = torch.as_tensor(np.array(rew_l), dtype=torch.float32)
    mean, log_std = policy.dist_params(s, 0)
    loss = -(gaussian_log_prob(mean, log_std, a) * g).mean()
    opt.zero_grad()
    loss.backward()
    opt.step()


def _jobs(env_name: str) -> dict[str, Callable[[], None]]:
    """The timed jobs (module doc), each one iteration, on a fresh setup of ``env_name``."""
    nav_type = int(env_name[-1])
    env = EnvConfig(name=env_name, family="navigation", nav_type=nav_type)
    setup = build_setup({"env": asdict(env), "tasks": {**asdict(TasksConfig()), "num_unseen": 0}})
    family, seq = setup.family, setup.tasks
    rng = np.random.default_rng(0)
    env = AugmentedBatch(family, np.repeat(seq.params[:1], 16, axis=0), seq.perm, rng)
    floor_policy = MultiHeadPolicy(family.obs_dim, 2)
    floor_opt = torch.optim.SGD(floor_policy.parameters(), lr=0.02)
    floors_k = {}
    for k in (2, 5):  # floors that include the distillation math over k heads
        p = MultiHeadPolicy(family.obs_dim, 2, num_heads=k)
        floors_k[k] = (
            p,
            torch.optim.SGD(p.parameters(), lr=0.02),
            copy.deepcopy(p).requires_grad_(False),
        )
    gym_policy = MultiHeadPolicy(family.obs_dim, 2)
    gym_opt = torch.optim.SGD(gym_policy.parameters(), lr=0.02)
    methods = {
        "naive": _method("naive", family, 1, rng),
        "dacorl_k1": _method("dacorl", family, 2, rng),  # 2nd period: teacher on
        "dacorl_k5": _method("dacorl", family, 5, rng),
    }

    def runner_iteration(m):
        def f():
            ro = collect(env, lambda o: m.act(o, rng), family.horizon)
            m.update(ro)

        return f

    jobs = {
        "floor": lambda: _floor_iteration(floor_policy, floor_opt, family.obs_dim, rng),
        "floor_k2": lambda: _floor_iteration(*floors_k[2][:2], family.obs_dim, rng, floors_k[2][2]),
        "floor_k5": lambda: _floor_iteration(*floors_k[5][:2], family.obs_dim, rng, floors_k[5][2]),
        **{k: runner_iteration(m) for k, m in methods.items()},
        "gym_loop": lambda: _gym_loop(gym_policy, gym_opt, nav_type, seq.params[0], rng),
    }
    return jobs


def _time_jobs(jobs: dict[str, Callable[[], None]], repeats: int) -> dict[str, list[float]]:
    """Milliseconds of each job per round, after a warm-up; rounds interleave the jobs."""
    times: dict[str, list[float]] = {k: [] for k in jobs}
    for f in jobs.values():  # warm-up
        f()
    for r in range(repeats):
        for k, f in jobs.items():
            if k == "gym_loop" and r % 4:  # slow: a quarter of the repeats is plenty
                continue
            t0 = time.perf_counter()
            f()
            times[k].append((time.perf_counter() - t0) * 1e3)
    return times


def bench_navigation(env_name: str = "navigation_type1", repeats: int = 20) -> dict:
    """Medians (ms) of the jobs above over ``repeats`` interleaved rounds, and their ratios to
    ``floor`` (and of the DaCoRL iterations to the floor with the same distillation math)."""
    use_one_thread()
    torch.manual_seed(0)
    times = _time_jobs(_jobs(env_name), repeats)
    med = {k: statistics.median(v) for k, v in times.items()}
    out = {"env": env_name, "repeats": repeats, "median_ms": med}
    out["ratio_to_floor"] = {k: med[k] / med["floor"] for k in med if k != "floor"}
    # DaCoRL against the floor that includes the same distillation math
    out["ratio_to_own_floor"] = {
        "dacorl_k1": med["dacorl_k1"] / med["floor_k2"],
        "dacorl_k5": med["dacorl_k5"] / med["floor_k5"],
    }
    # dacorl_k1 has heads 0 and 1 (a period after the first); "k1" names one distilled head
    return out
