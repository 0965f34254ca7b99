"""Sweeps on a real SLURM cluster (slurmctld + slurmd + munge on this machine, brought up by
``tests/cluster/slurm_up.sh``; ``make test-scale``), through ``hydra/launcher=slurm``
(submitit): a sweep, a job requeued in the middle of its run, a job run into its time limit,
and the array's parallelism limit."""

from __future__ import annotations

import math
import re
from datetime import datetime
from pathlib import Path

import pytest
import yaml
from cluster_common import (
    BASE,
    MEDIUM,
    MEDIUM_ITERATIONS,
    TINY,
    QueueWatch,
    assert_same_result,
    finish,
    overlap_max,
    resumes,
    sh,
    slurm_final,
    slurm_jobs,
    start_train,
    submitit_logs,
    summary,
    sweep_job_ids,
    wait_for,
)

pytestmark = pytest.mark.scale

RUN = "{num}_navigation_type1_dacorl_seed{seed}"  # conf/config.yaml's hydra.sweep.subdir


def slurm_sweep(partition: str, sweep: Path, *overrides: str, log: Path):
    return start_train(
        "-m",
        "hydra/launcher=slurm",
        f"hydra.launcher.partition={partition}",
        *overrides,
        f"hydra.sweep.dir={sweep}",
        log=log,
    )


def when(stamp: str) -> float:
    return datetime.fromisoformat(stamp).timestamp()


def check_tiny_sweep(sweep: Path, partition: str) -> list[dict]:
    """Three finished jobs, one per seed, each in a run directory of its own; Slurm's record of
    each (what it asked for and when it ran)."""
    jobs = sweep_job_ids(sweep)
    array = jobs[0].split("_")[0]
    assert jobs == [f"{array}_{i}" for i in range(3)], jobs
    records = sorted(slurm_final(array), key=lambda r: int(r["ArrayTaskId"]))
    assert [r["ArrayTaskId"] for r in records] == ["0", "1", "2"]
    for r in records:
        # the preset's resources reached SLURM: partition, 1 CPU, 4 GB, 1440 min
        assert (r["JobState"], r["Partition"], r["NumCPUs"]) == ("COMPLETED", partition, "1")
        assert r["MinMemoryNode"] == "4G" and r["TimeLimit"] == "1-00:00:00", r
    for seed in range(3):
        run_dir = sweep / RUN.format(num=seed, seed=seed)
        assert summary(run_dir)["seed"] == seed
        assert (run_dir / "metrics.mcap").stat().st_size > 0 and (run_dir / "train.log").exists()
        assert not (run_dir / "checkpoint.pt").exists()
        hydra = yaml.safe_load((run_dir / ".hydra" / "hydra.yaml").read_text())["hydra"]
        assert hydra["job"]["id"] == f"{array}_{seed}"  # each job its own SLURM job and dir
    return records


def test_slurm_sweep(partition, tmp_path):
    """(a) ``seed=0,1,2`` as a SLURM array: every job finishes in its own run directory, with
    the preset's resources; both CPUs of the node are used at once."""
    sweep = tmp_path / "sweep"
    with QueueWatch(partition) as watch:
        proc = slurm_sweep(partition, sweep, *TINY, "seed=0,1,2", log=tmp_path / "sweep.out")
        finish(proc, timeout=600, slurm_sweep=sweep)
    records = check_tiny_sweep(sweep, partition)
    ran = [(when(r["StartTime"]), when(r["EndTime"])) for r in records]
    assert overlap_max(ran) == 2 and watch.max_running <= 2  # the node's 2 CPUs, no more


def test_slurm_array_parallelism(partition, tmp_path):
    """(d) ``hydra.launcher.array_parallelism=1``: the same three jobs never run two at once,
    although the node has room for two."""
    sweep = tmp_path / "sweep"
    with QueueWatch(partition) as watch:
        proc = slurm_sweep(
            partition,
            sweep,
            *TINY,
            "seed=0,1,2",
            "hydra.launcher.array_parallelism=1",
            log=tmp_path / "sweep.out",
        )
        finish(proc, timeout=600, slurm_sweep=sweep)
    records = check_tiny_sweep(sweep, partition)
    scripts = "".join(p.read_text() for p in (sweep / ".submitit").rglob("*.sh"))
    assert "#SBATCH --array=0-2%1" in scripts
    assert watch.max_running == 1 and len(watch.running_seen) == 3
    ran = [(when(r["StartTime"]), when(r["EndTime"])) for r in records]
    assert overlap_max(ran) == 1


def test_slurm_requeue_resumes(partition, medium_reference, tmp_path):
    """(b) ``scontrol requeue`` in the middle of a run (after its first period): the job
    restarts (SLURM_RESTART_COUNT=1), resumes from its checkpoint in the same run directory
    and ends with the uninterrupted run's summary."""
    sweep = tmp_path / "sweep"
    run_dir = sweep / RUN.format(num=0, seed=0)
    log = run_dir / "train.log"
    with QueueWatch(partition, release=True) as watch:
        proc = slurm_sweep(partition, sweep, *MEDIUM, "seed=0", log=tmp_path / "sweep.out")
        wait_for(
            lambda: log.exists() and "period 1/3" in log.read_text(),
            600,
            "the end of the first period",
            proc=proc,
        )
        (job,) = sweep_job_ids(sweep)
        assert slurm_jobs(job)[0]["JobState"] == "RUNNING"
        sh("scontrol", "requeue", job)
        finish(proc, timeout=900, slurm_sweep=sweep)
    (record,) = slurm_final(job)
    assert record["JobState"] == "COMPLETED" and record["Restarts"] == "1"
    assert job in watch.released
    result = summary(run_dir)
    assert result["resumed_parts"] == 1
    ((period, iteration, part),) = resumes(run_dir)
    assert part == 1 and (period - 1) * 100 + iteration >= 100  # not from the start
    assert_same_result(result, medium_reference)


def test_slurm_time_limit_requeues(partition, medium_reference, tmp_path):
    """(c) A job longer than its time limit (1 min, the shortest SLURM has): SLURM signals it
    (USR2, ``signal_delay_s`` before the limit), submitit requeues it, the requeued job resumes
    from its last checkpoint, until the run is done, with the uninterrupted run's summary.

    The run is sized from this machine's speed (the reference run) to take about 100 s of
    compute: twice what a job gets before its signal (20-50 s after it starts: SLURM checks
    time limits every 30 s), so that it is interrupted even if the machine gets faster
    meanwhile; up to 30 requeues if it gets slower."""
    per_iteration = medium_reference["wall_time_s"] / MEDIUM_ITERATIONS
    ipt = 10 * min(max(math.ceil(100 / per_iteration / 2 / 10), 30), 1000)  # eval_every | ipt
    cfg = [
        *BASE,
        "tasks.num_tasks=2",
        f"protocol.iterations_per_task={ipt}",
        "protocol.eval_every=10",
        "seed=0",
    ]
    reference = start_train(
        *cfg, f"hydra.run.dir={tmp_path / 'reference'}", log=tmp_path / "reference.out"
    )
    sweep = tmp_path / "sweep"
    run_dir = sweep / RUN.format(num=0, seed=0)
    try:
        with QueueWatch(partition, release=True):
            proc = slurm_sweep(
                partition,
                sweep,
                *cfg,
                "hydra.launcher.timeout_min=1",
                "hydra.launcher.signal_delay_s=10",
                "hydra.launcher.max_num_timeout=30",
                log=tmp_path / "sweep.out",
            )
            finish(proc, timeout=1200, slurm_sweep=sweep)
        finish(reference, timeout=600)
    finally:
        reference.kill()
    (job,) = sweep_job_ids(sweep)
    (record,) = slurm_final(job)
    logs = submitit_logs(sweep)

    def events(text: str) -> int:  # submitit's own log lines (each appears in several logs)
        return len(set(re.findall(rf"submitit \w+ \(([^)]*)\) - {text}", logs)))

    signalled = events("Caught signal SIGUSR2 on \\S+: this job is timed-out")
    requeued = events(f"Requeued job {job} ")
    assert signalled >= 1, f"never signalled: the run ended before its time limit\n{logs[-3000:]}"
    assert requeued == signalled and record["Restarts"] == str(requeued)
    assert record["JobState"] == "COMPLETED" and record["TimeLimit"] == "00:01:00"
    result = summary(run_dir)
    # every attempt after the first resumed from the checkpoint its predecessor left, each
    # further on than the one before
    parts = resumes(run_dir)
    assert result["resumed_parts"] == requeued == len(parts)
    assert [part for _, _, part in parts] == list(range(1, requeued + 1))
    progress = [(period - 1) * ipt + iteration for period, iteration, _ in parts]
    assert 0 < progress[0] and progress == sorted(set(progress)), parts
    assert_same_result(result, summary(tmp_path / "reference"))
