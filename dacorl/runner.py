"""The runner: one continual-learning run over a task sequence, start to summary.

It orchestrates and records; everything method-specific sits behind ``dacorl.methods.Method``.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import platform
import signal
import subprocess
import sys
import threading
import time
from importlib import metadata as importlib_metadata
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from dacorl.checkpoint import (
    LATEST,
    PREVIOUS,
    CheckpointError,
    load_checkpoint,
    save_checkpoint,
)
from dacorl.config import ConfigError, validate
from dacorl.context import explore
from dacorl.context.replay import detection_rng
from dacorl.envs import AugmentedBatch, make_family
from dacorl.evaluation import evaluate
from dacorl.identity import check_identity, write_identity
from dacorl.methods import make_method
from dacorl.metrics import adjusted_rand_index, forgetting, r_bar_ave
from dacorl.rollout import collect
from dacorl.tasks import sequence_from_config
from dacorl.threads import use_one_thread
from dacorl.tracking import Tracker, make_sinks
from dacorl.tracking.reader import record_parts

log = logging.getLogger("dacorl")

PAPER_PROTOCOL = "1000 iterations per task, a test every 100 (protocol=paper)"
# Measured single-core run times (README "Cost of the full reproduction"), said before a long
# run starts so nobody is surprised by a many-hour Ant run.
EXPECTED_TIME = {
    ("hopper", "paper"): "0.8-2.2 h", ("halfcheetah", "paper"): "about 1.5 h",
    ("ant", "paper"): "3.3-5.1 h", ("hopper", "quick"): "about 35 min",
    ("halfcheetah", "quick"): "about 33 min", ("ant", "quick"): "about 53 min",
    ("navigation", "paper"): "17-19 min", ("navigation", "quick"): "about 2.5 min",
}
PACKAGES = ("torch", "numpy", "hydra-core", "omegaconf", "gymnasium", "mujoco", "mcap",
            "rerun-sdk")


def git_info() -> dict[str, str]:
    root = Path(__file__).resolve().parent.parent
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                                text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=root, capture_output=True, text=True, timeout=10).stdout
        return {"commit": commit or "unknown", "dirty": str(bool(dirty.strip())).lower()}
    except (OSError, subprocess.SubprocessError):
        return {"commit": "unknown", "dirty": "unknown"}


def versions() -> dict[str, str]:
    out = {"python": platform.python_version(), "host": platform.node()}
    for p in PACKAGES:
        try:
            out[p] = importlib_metadata.version(p)
        except importlib_metadata.PackageNotFoundError:
            out[p] = "absent"
    return out


def write_json_atomic(path: Path, data: dict) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=2))
    os.replace(tmp, path)


def wants_resume(cfg) -> bool:
    """``resume=true``, or a SLURM job that was requeued (its restart count is set)."""
    return bool(cfg.resume) or int(os.environ.get("SLURM_RESTART_COUNT", "0") or 0) > 0


class StopFlag:
    """Turns SIGTERM/SIGINT into a request honoured at the next iteration boundary."""

    def __init__(self):
        self.requested = False
        self.signal_name = ""

    def _handle(self, signum, frame):
        self.requested = True
        self.signal_name = signal.Signals(signum).name

    @contextlib.contextmanager
    def installed(self):
        # Signals can only be handled on the main thread; under submitit, SIGTERM is part of
        # its own requeue protocol (USR2 checkpoints and requeues; the job then resumes here).
        if (threading.current_thread() is not threading.main_thread()
                or os.environ.get("SUBMITIT_EXECUTOR")):
            yield self
            return
        old = {s: signal.signal(s, self._handle) for s in (signal.SIGTERM, signal.SIGINT)}
        try:
            yield self
        finally:
            for s, h in old.items():
                signal.signal(s, h)


def drain_events(method, tracker: Tracker, global_iteration: int) -> None:
    for kind, text in method.events:
        tracker.log("/event", {"global_iteration": global_iteration, "kind": kind,
                               "text": text})
        log.info("event at iteration %d: %s: %s", global_iteration, kind, text)
    method.events.clear()


def start_afresh(out_dir: Path, cfg) -> None:
    """A fresh start owns the directory's record: part files of an earlier attempt (whose
    checkpoints are gone) would otherwise be joined onto this run's history."""
    for stem, suffix in (("metrics", ".mcap"), ("run", ".rrd")):
        for part in record_parts(out_dir, stem, suffix)[1:]:
            if ".part" in part.name:
                part.unlink()
    write_identity(out_dir, cfg)


class RunDirInUse(ConfigError):
    """The run directory already holds a run that must not be overwritten."""


class Interrupted(Exception):
    """SIGTERM/SIGINT arrived: the run checkpointed and stops; ``resume=true`` continues it."""


EXIT_INTERRUPTED = 75  # EX_TEMPFAIL: "try again": the run is resumable


def run(cfg: DictConfig, out_dir: str | Path) -> dict:
    """Train ``cfg.method`` on the task sequence of ``cfg.env``; write the run directory.

    With ``cfg.resume`` (or under a SLURM requeue) an existing checkpoint in ``out_dir`` is
    continued; the result is identical to an uninterrupted run's apart from timings.
    """
    validate(cfg)
    use_one_thread()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    resume = wants_resume(cfg)
    finished = out_dir / "summary.json"
    if resume:
        check_identity(out_dir, cfg)
    if finished.exists():  # a finished result is never overwritten
        if resume:
            log.info("%s already holds a finished run; nothing to do", out_dir)
            return json.loads(finished.read_text())
        raise RunDirInUse(f"{out_dir} already holds a finished run; choose another "
                          "hydra.run.dir (or pass resume=true to skip it)")
    if not resume and any((out_dir / n).exists() for n in (LATEST, PREVIOUS)):
        raise RunDirInUse(f"{out_dir} holds an interrupted run; resume=true continues it "
                          "(or choose another hydra.run.dir)")

    family = make_family(cfg.env)
    t = cfg.tasks
    seq = sequence_from_config(family, t)
    T, ipt, every = seq.num_tasks, cfg.protocol.iterations_per_task, cfg.protocol.eval_every
    batch = cfg.algo.batch_episodes
    m_feat = cfg.context.feature_episodes
    horizon = family.horizon

    try:
        ckpt = load_checkpoint(out_dir) if resume else None
    except CheckpointError as e:
        raise RunDirInUse(str(e)) from None
    if ckpt is None:
        start_afresh(out_dir, cfg)
        torch.manual_seed(cfg.seed)
        st = {
            "rng": np.random.default_rng([cfg.seed, 0]),  # training rollouts
            "feat_rng": detection_rng(cfg.seed),  # context-detection exploration
            "method": make_method(cfg, family.obs_dim, family.act_dim,
                                  np.random.default_rng([cfg.seed, 1])),
            "period": 0, "iteration": 0, "context": 0, "part": 0, "elapsed_s": 0.0,
            "r_ave": [], "eval_iters": [], "initial": [], "n_tests": 0,
            "transfer": np.full((T, T), np.nan),
            "episodes": {"context_detection": 0, "policy_learning": 0, "evaluation": 0,
                         "test_selection": 0},
            "env_steps": 0,
        }
    else:
        st = ckpt
        st["part"] += 1
        torch.set_rng_state(st.pop("torch_rng"))
    method, rng = st["method"], st["rng"]

    # The tracker first, so the run's first log lines reach every sink.
    tracker = Tracker(make_sinks(cfg, out_dir, st["part"]), st.get("log_counts"))
    tracker.metadata("config", {"yaml": OmegaConf.to_yaml(cfg)})
    tracker.metadata("versions", versions())
    tracker.metadata("git", git_info())
    tracker.metadata("tasks", {"params": json.dumps(seq.params.tolist()),
                               "labels": json.dumps(seq.labels.tolist()),
                               "unseen_params": json.dumps(seq.unseen_params.tolist()),
                               "unseen_labels": json.dumps(seq.unseen_labels.tolist())})
    if ckpt is None:
        log.info("protocol=%s: %d iterations per task, a test every %d; the paper uses %s",
                 cfg.protocol.name, ipt, every, PAPER_PROTOCOL)
    else:
        tracker.metadata("resume", {"part": str(st["part"]),
                                    "global_iteration": str(st["period"] * ipt
                                                            + st["iteration"]),
                                    "counts": json.dumps(tracker.counts)})
        log.info("protocol=%s: resuming from the checkpoint at period %d, iteration %d "
                 "(part %d); the paper uses %s", cfg.protocol.name, st["period"] + 1,
                 st["iteration"], st["part"], PAPER_PROTOCOL)
    log.info("env=%s method=%s algo=%s head_init=%s seed=%d tasks.seed=%d: %d tasks, obs %d, "
             "act %d", cfg.env.name, cfg.method.name, cfg.algo.name, cfg.head_init.name,
             cfg.seed, t.seed, T, family.obs_dim, family.act_dim)
    key = "navigation" if cfg.env.family == "navigation" else cfg.env.name
    expected = EXPECTED_TIME.get((key, cfg.protocol.name))
    if expected and T == 50:
        log.info("expected time of this run on one core here (DaCoRL): %s", expected)

    episodes = st["episodes"]
    # Test-time selection features do not depend on the policy: computed once per run
    # (and recomputed identically on resume: their generator is seeded afresh).
    test_expl = unseen_expl = None
    if method.uses_features:
        sel_rng = np.random.default_rng([cfg.seed, 3])
        test_expl = explore(family, seq.params, seq.perm, m_feat, sel_rng)
        unseen_expl = explore(family, seq.unseen_params, seq.perm, m_feat, sel_rng)
        episodes["test_selection"] = (T + len(seq.unseen_params)) * m_feat

    def elapsed() -> float:
        return st["elapsed_s"] + time.perf_counter() - t_start

    def checkpoint() -> None:
        state = {k: v for k, v in st.items()}
        state["elapsed_s"] = elapsed()
        state["torch_rng"] = torch.get_rng_state()
        state["log_counts"] = dict(tracker.counts)
        save_checkpoint(out_dir, state)

    r_ave, transfer = st["r_ave"], st["transfer"]
    stop = StopFlag()
    bar = tqdm(total=T * ipt, initial=st["period"] * ipt + st["iteration"], file=sys.stderr,
               dynamic_ncols=True, leave=False,
               disable=not (cfg.progress and sys.stderr.isatty()))
    try:
        with stop.installed():
            while st["period"] < T:
                period = st["period"]
                if st["iteration"] == 0:
                    expl = None
                    if method.uses_features:
                        expl = explore(family, seq.params[period:period + 1], seq.perm,
                                       m_feat, st["feat_rng"])
                        episodes["context_detection"] += m_feat
                    k_before = method.num_contexts if period else 0
                    st["context"] = method.start_period(period, expl,
                                                        int(seq.labels[period]))
                    tracker.log("/period", {
                        "period": period, "context": st["context"],
                        "true_context": int(seq.labels[period]),
                        "new_context": method.num_contexts > k_before,
                        "feature": None if expl is None else expl.features[0],
                        "task_params": seq.params[period], **method.context_state()})
                    drain_events(method, tracker, period * ipt)
                z = st["context"]
                env = AugmentedBatch(family,
                                     np.repeat(seq.params[period][None], batch, axis=0),
                                     seq.perm, rng)
                while st["period"] == period:
                    it = st["iteration"]
                    ro = collect(env, lambda o: method.act(o, rng), horizon)
                    train_return = float(ro.episode_returns.mean())
                    if it == 0:
                        st["initial"].append(train_return)
                    losses = method.update(ro)
                    episodes["policy_learning"] += batch
                    st["env_steps"] += ro.num_steps
                    st["iteration"] = it + 1
                    gi = period * ipt + it + 1
                    tracker.log("/train", {"global_iteration": gi, "period": period,
                                           "iteration": it + 1, "context": z,
                                           "train_return": train_return, **losses,
                                           "wall_time_s": elapsed()})
                    drain_events(method, tracker, gi)
                    bar.update(1)
                    if (it + 1) % every == 0:
                        keys = method.select(test_expl, seq.labels)
                        eval_rng = np.random.default_rng([cfg.seed, 4, st["n_tests"]])
                        returns = evaluate(method, family, seq.params, seq.perm, keys,
                                           cfg.eval.episodes, eval_rng,
                                           cfg.eval.deterministic)
                        st["n_tests"] += 1
                        episodes["evaluation"] += T * cfg.eval.episodes
                        r_ave.append(float(returns.mean()))
                        st["eval_iters"].append(gi)
                        if it + 1 == ipt:
                            transfer[:, period] = returns
                        f_so_far = forgetting(transfer[:, :period]) if period else None
                        tracker.log("/test", {"global_iteration": gi, "period": period,
                                              "iteration": it + 1, "returns": returns,
                                              "policy_keys": keys, "R_ave": r_ave[-1],
                                              "R_bar_ave": r_bar_ave(r_ave),
                                              "forgetting": f_so_far,
                                              "wall_time_s": elapsed()})
                        if it + 1 == ipt:
                            log.info("period %d/%d: context %d (true %d), K=%d, R_ave %.3f",
                                     period + 1, T, z, seq.labels[period],
                                     method.num_contexts, r_ave[-1])
                        if it + 1 == ipt:  # the checkpoint resumes at the next period
                            st["period"], st["iteration"] = period + 1, 0
                        checkpoint()
                        tracker.flush()
                        bar.set_postfix(period=f"{period + 1}/{T}", R_ave=f"{r_ave[-1]:.2f}",
                                        K=method.num_contexts, refresh=False)
                    if stop.requested:
                        checkpoint()
                        tracker.flush()
                        raise Interrupted(f"interrupted by {stop.signal_name} at global "
                                          f"iteration {gi}; checkpointed, resumable: run the "
                                          "same command with resume=true")

        generalization = float("nan")
        if len(seq.unseen_params) and cfg.eval.generalization_episodes > 0:
            keys = method.select(unseen_expl, seq.unseen_labels)
            g_rng = np.random.default_rng([cfg.seed, 5])
            g = evaluate(method, family, seq.unseen_params, seq.perm, keys,
                         cfg.eval.generalization_episodes, g_rng, cfg.eval.deterministic)
            generalization = float(g.mean())
            episodes["evaluation"] += len(seq.unseen_params) * cfg.eval.generalization_episodes

        summary = {
            "env": cfg.env.name, "method": cfg.method.name, "seed": int(cfg.seed),
            "tasks_seed": int(t.seed), "protocol": cfg.protocol.name,
            "algo": cfg.algo.name, "head_init": cfg.head_init.name,
            "alpha": float(cfg.context.alpha), "sigma": float(cfg.context.sigma),
            "assumes": OmegaConf.to_container(cfg.method.assumes),
            "R_bar_ave": r_bar_ave(r_ave), "R_ave": r_ave, "eval_iterations": st["eval_iters"],
            "transfer_matrix": transfer.tolist(), "forgetting": forgetting(transfer),
            "initial_performance": float(np.mean(st["initial"])),
            "generalization": generalization,
            "num_contexts": int(method.num_contexts),
            "context_assignments": [int(a) for a in method.assignments],
            "true_contexts": seq.labels.tolist(),
            "ari": adjusted_rand_index(seq.labels, method.assignments),
            "episodes": episodes, "env_steps": int(st["env_steps"]), "iterations": T * ipt,
            "wall_time_s": elapsed(), "resumed_parts": int(st["part"]),
            "git": git_info(), "versions": versions(),
            **method.summary_extra(),
        }
        tracker.log("/summary", summary)
        tracker.flush()  # the record holds its summary before summary.json exists: a kill in
        # between leaves a resumable run, a kill after it a finished one
        write_json_atomic(out_dir / "summary.json", summary)
        for name in (LATEST, PREVIOUS):  # the summary supersedes them; they cost disk
            (out_dir / name).unlink(missing_ok=True)
        log.info("done: R_bar_ave %.3f, forgetting %.3f, K_T %d, ARI %.3f, %.1f s",
                 summary["R_bar_ave"], summary["forgetting"], summary["num_contexts"],
                 summary["ari"], summary["wall_time_s"])
        return summary
    finally:
        bar.close()
        tracker.close()
