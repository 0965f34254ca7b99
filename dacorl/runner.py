"""The runner: one continual-learning run over a task sequence, start to summary.

``run`` is the thin driver: check the config and the run directory, build the run
(:mod:`dacorl.build`), take back a checkpoint's state (:mod:`dacorl.run_state`), run the
continual loop (:mod:`dacorl.loop`) with the callbacks that record, checkpoint, draw progress
and honour signals (:mod:`dacorl.callbacks`), then write the summary (:mod:`dacorl.summary`).
"""

from __future__ import annotations

import json
import logging
import os
import time
from pathlib import Path

import torch
import yaml
from omegaconf import DictConfig, OmegaConf

from dacorl import signals
from dacorl.build import RunSetup, build_method, build_setup
from dacorl.callbacks import (
    CheckpointCallback,
    FlushCallback,
    ProgressCallback,
    RecordCallback,
    SignalCallback,
)
from dacorl.checkpoint import LATEST, PREVIOUS, CheckpointError, load_checkpoint
from dacorl.config import validate
from dacorl.files import write_atomic
from dacorl.identity import check_commit, check_identity, write_identity
from dacorl.loop import ContinualLoop, Interrupted, LoopSettings
from dacorl.overrides import inferred_overrides
from dacorl.provenance import git_info, versions
from dacorl.run_state import RunState
from dacorl.runlock import RunDirInUse, RunLock
from dacorl.summary import build_summary
from dacorl.threads import use_one_thread
from dacorl.tracking import Tracker, make_sinks
from dacorl.tracking.reader import record_parts

log = logging.getLogger("dacorl")

__all__ = ["EXIT_INTERRUPTED", "Interrupted", "RunDirInUse", "StorageError", "run"]

PAPER_PROTOCOL = "1000 iterations per task, a test every 100 (protocol=paper)"
# Measured single-core run times (docs/scaling.md "Cost of the full reproduction"; navigation
# at the paper's protocol: the campaign's runs, two at a time, docs/campaign.md, on the two
# kinds of CPU it ran on), said before a long run starts so nobody is surprised by a many-hour
# Ant run. (env, protocol[, method]).
EXPECTED_TIME = {
    ("hopper", "paper"): "0.8-2.2 h",
    ("halfcheetah", "paper"): "2.7-3.0 h",  # measured, two runs side by side (docs/scaling.md)
    ("ant", "paper"): "3.3-5.1 h",
    ("hopper", "quick"): "about 35 min",
    ("halfcheetah", "quick"): "about 33 min",
    ("ant", "quick"): "1.6-2.5 h",  # 96 CPU-min measured; 2 h 26 min on a shared core
    ("navigation", "paper"): "14-26 min, up to 75 on a 2.0 GHz AMD EPYC",
    # its distillation into every head at each period's end (docs/campaign.md, measured)
    ("navigation", "paper", "cdkd"): "20-61 min",
    ("navigation", "quick"): "about 2.5 min",
}
EXIT_INTERRUPTED = 75  # EX_TEMPFAIL: "try again": the run is resumable


def wants_resume(cfg) -> bool:
    """``resume=true``, or a SLURM job that was requeued (its restart count is set)."""
    return bool(cfg.resume) or int(os.environ.get("SLURM_RESTART_COUNT", "0") or 0) > 0


def start_afresh(out_dir: Path, cfg) -> None:
    """A fresh start owns the directory's record: part files of an earlier attempt (whose
    checkpoints are gone) would otherwise be joined onto this run's history."""
    for stem, suffix in (("metrics", ".mcap"), ("run", ".rrd")):
        for part in record_parts(out_dir, stem, suffix)[1:]:
            if ".part" in part.name:
                part.unlink()
    write_identity(out_dir, cfg)


def check_run_dir(out_dir: Path, cfg, resume: bool) -> dict | None:
    """The finished summary if ``resume`` and the directory holds one; raises RunDirInUse
    when the directory holds a run this command must not overwrite."""
    finished = out_dir / "summary.json"
    if resume:
        check_identity(out_dir, cfg)
    if finished.exists():  # a finished result is never overwritten
        if resume:
            log.info("%s already holds a finished run; nothing to do", out_dir)
            return json.loads(finished.read_text())
        raise RunDirInUse(
            f"{out_dir} already holds a finished run; choose another "
            "hydra.run.dir (or pass resume=true to skip it)"
        )
    interrupted = any((out_dir / n).exists() for n in (LATEST, PREVIOUS))
    if interrupted and resume:
        check_commit(out_dir)  # an interrupted run continues at the code it began with
    if interrupted and not resume:
        raise RunDirInUse(
            f"{out_dir} holds an interrupted run; resume=true continues it "
            "(or choose another hydra.run.dir)"
        )
    return None


def open_tracker(cfg, out_dir: Path, setup: RunSetup, st: RunState, resumed: bool) -> Tracker:
    """The run's sinks, with the run's metadata written first (config, code, tasks)."""
    seq, ipt = setup.tasks, cfg.protocol.iterations_per_task
    tracker = Tracker(make_sinks(cfg, out_dir, st.part), st.log_counts)
    config = {"yaml": OmegaConf.to_yaml(cfg)}
    overrides = out_dir / ".hydra" / "overrides.yaml"
    # as text: the MCAP alone tells which settings the command changed (analysis/departures.py)
    if overrides.is_file():  # the launch's command line (launch/train.py writes it first)
        config["overrides_yaml"] = overrides.read_text()
    elif (inferred := inferred_overrides(cfg)) is not None:  # a run made from Python
        config["overrides_yaml"] = yaml.safe_dump(inferred)
    tracker.metadata("config", config)
    tracker.metadata("versions", versions())
    tracker.metadata("git", git_info())
    tracker.metadata(
        "tasks",
        {
            "params": json.dumps(seq.params.tolist()),
            "labels": json.dumps(seq.labels.tolist()),
            "unseen_params": json.dumps(seq.unseen_params.tolist()),
            "unseen_labels": json.dumps(seq.unseen_labels.tolist()),
        },
    )
    if resumed:
        tracker.metadata(
            "resume",
            {
                "part": str(st.part),
                "global_iteration": str(st.global_iteration(ipt)),
                "counts": json.dumps(tracker.counts),
            },
        )
    return tracker


def log_start(cfg, setup: RunSetup, st: RunState, resumed: bool) -> None:
    p, fam, T = cfg.protocol, setup.family, setup.tasks.num_tasks
    if resumed:
        log.info(
            "protocol=%s: resuming from the checkpoint at period %d, iteration %d "
            "(part %d); the paper uses %s",
            p.name,
            st.period + 1,
            st.iteration,
            st.part,
            PAPER_PROTOCOL,
        )
    else:
        log.info(
            "protocol=%s: %d iterations per task, a test every %d; the paper uses %s",
            p.name,
            p.iterations_per_task,
            p.eval_every,
            PAPER_PROTOCOL,
        )
    log.info(
        "env=%s method=%s algo=%s head_init=%s seed=%d tasks.seed=%d: %d tasks, obs %d, act %d",
        cfg.env.name,
        cfg.method.name,
        cfg.algo.name,
        cfg.head_init.name,
        cfg.seed,
        cfg.tasks.seed,
        T,
        fam.obs_dim,
        fam.act_dim,
    )
    key = "navigation" if cfg.env.family == "navigation" else cfg.env.name
    expected = EXPECTED_TIME.get((key, p.name, cfg.method.name), EXPECTED_TIME.get((key, p.name)))
    if expected and T == 50:
        log.info(
            "expected time of this run on one core (measured, two runs side by side): %s", expected
        )


class StorageError(Interrupted):
    """An I/O error (a full disk, a permission lost) ended the run; the last good checkpoint
    is kept: ``resume=true`` continues it once the cause is fixed."""


def run(cfg: DictConfig, out_dir: str | Path) -> dict:
    """Train ``cfg.method`` on the task sequence of ``cfg.env``; write the run directory.

    With ``cfg.resume`` (or under a SLURM requeue) an existing checkpoint in ``out_dir`` is
    continued; the result is identical to an uninterrupted run's apart from timings. The
    directory is locked for the run's lifetime; SIGTERM/SIGINT (from the start on) and I/O
    errors end it with :class:`Interrupted` (exit 75: resumable).
    """
    validate(cfg)
    use_one_thread()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stop = SignalCallback()
    requeued = int(os.environ.get("SLURM_RESTART_COUNT", "0") or 0) > 0
    try:
        with stop.installed(), RunLock(out_dir, wait_s=LOCK_WAIT_REQUEUED_S if requeued else 0):
            return _run_locked(cfg, out_dir, stop)
    except Interrupted:
        signals.clear()  # honoured: a later run in this process starts clean
        raise


#: how long a requeued SLURM job waits for the original to release the run directory
LOCK_WAIT_REQUEUED_S = 120.0


def start_or_restore(cfg, out_dir: Path, setup: RunSetup, resume: bool):
    """(run state, method, resumed): a fresh start, or the checkpoint's state taken back.

    The method is built from the config on a resume too, then takes its saved state back: a
    checkpoint holds plain data only (dacorl.state), never objects."""
    try:
        ckpt = load_checkpoint(out_dir) if resume else None
    except CheckpointError as e:
        raise RunDirInUse(str(e)) from None
    if ckpt is None:
        start_afresh(out_dir, cfg)
        torch.manual_seed(cfg.seed)
        st = RunState.fresh(cfg.seed, setup.tasks.num_tasks)
    method = build_method(cfg, setup)
    if ckpt is not None:
        st = RunState.from_plain(ckpt["run"])
        method.load_state_dict(ckpt["method"])
        st.part += 1
        torch.set_rng_state(ckpt["torch_rng"])  # after the build, which draws from it
    return st, method, ckpt is not None


def _stopped_before_training(stop: SignalCallback) -> None:
    reason = stop.stop_reason()
    if reason:
        raise Interrupted(
            f"interrupted by {reason} during start-up, before any training of "
            "this part; nothing is lost: run the same command (with "
            "resume=true if it had checkpointed before) to continue"
        )


def _run_locked(cfg: DictConfig, out_dir: Path, stop: SignalCallback) -> dict:
    t_start = time.perf_counter()
    resume = wants_resume(cfg)
    done = check_run_dir(out_dir, cfg, resume)
    if done is not None:
        return done
    setup = build_setup(cfg)
    st, method, resumed = start_or_restore(cfg, out_dir, setup, resume)
    _stopped_before_training(stop)

    def elapsed() -> float:
        return st.elapsed_s + time.perf_counter() - t_start

    # The tracker first, so the run's first log lines reach every sink.
    tracker = open_tracker(cfg, out_dir, setup, st, resumed=resumed)
    log_start(cfg, setup, st, resumed=resumed)
    ipt = cfg.protocol.iterations_per_task
    progress = ProgressCallback(
        setup.tasks.num_tasks * ipt, st.global_iteration(ipt), bool(cfg.progress)
    )
    callbacks = [
        RecordCallback(tracker),
        FlushCallback(tracker),
        CheckpointCallback(out_dir, tracker),
        progress,
        stop,
    ]
    failed = True
    try:
        loop = ContinualLoop(setup, method, st, LoopSettings.from_config(cfg), callbacks, elapsed)
        loop.run()
        generalization = loop.generalization(int(cfg.eval.generalization_episodes))
        summary = build_summary(cfg, setup, method, st, generalization, elapsed())
        tracker.log("/summary", summary)
        tracker.flush()  # the record holds its summary before summary.json exists: a kill in
        # between leaves a resumable run, a kill after it a finished one
        write_atomic(out_dir / "summary.json", json.dumps(summary, indent=2))
        failed = False
    except OSError as e:
        raise StorageError(_io_problem(e, st.global_iteration(ipt))) from None
    finally:
        progress.close()
        try:
            tracker.close()
        except OSError as e:  # a sink that cannot finish its file: never hides the first error
            if not failed:
                raise StorageError(_io_problem(e, st.global_iteration(ipt))) from None
            log.warning("a record file could not be closed cleanly: %s", e)
    for name in (LATEST, PREVIOUS):  # the summary supersedes them; they cost disk
        (out_dir / name).unlink(missing_ok=True)
    log.info(
        "done: R_bar_ave %.3f, forgetting %.3f, K_T %d, ARI %.3f, %.1f s",
        summary["R_bar_ave"],
        summary["forgetting"],
        summary["num_contexts"],
        summary["ari"],
        summary["wall_time_s"],
    )
    return summary


def _io_problem(e: OSError, global_iteration: int) -> str:
    where = f" ({e.filename})" if e.filename else ""
    return (
        f"I/O error at global iteration {global_iteration}: {e.strerror or e}{where}; the "
        "last good checkpoint is kept: fix the cause (e.g. free disk space) and run the "
        "same command with resume=true"
    )
