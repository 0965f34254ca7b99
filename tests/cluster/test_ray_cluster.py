"""A sweep on a real Ray cluster (``ray start --head`` on this machine, brought up by
``tests/cluster/ray_up.sh``; ``make test-scale``), submitted with ``hydra/launcher=ray`` to the
cluster's address: the launcher's process is only a driver, the jobs run in the cluster's
worker processes. One of them is killed in the middle of its run; Ray runs the job again and
it resumes from its checkpoint."""

from __future__ import annotations

import os
import re
import signal
from pathlib import Path

import pytest
from cluster_common import (
    MEDIUM,
    assert_same_result,
    finish,
    open_files_under,
    resumes,
    session_members,
    start_train,
    summary,
    wait_for,
)

pytestmark = pytest.mark.scale


def test_ray_killed_worker_job_is_retried_and_resumes(ray_cluster, medium_reference, tmp_path):
    sweep = tmp_path / "sweep"
    run0 = sweep / "0_navigation_type1_dacorl_seed0"
    log0 = run0 / "train.log"
    # resume=true: a job that Ray runs again finds its checkpoint and continues it (without
    # it, the retry would refuse the directory of an interrupted run)
    proc = start_train(
        "-m",
        "hydra/launcher=ray",
        f"hydra.launcher.ray.init.address={ray_cluster}",
        "resume=true",
        *MEDIUM,
        "seed=0,1",
        f"hydra.sweep.dir={sweep}",
        log=tmp_path / "sweep.out",
    )
    try:
        wait_for(
            lambda: log0.exists() and "period 1/3" in log0.read_text(),
            600,
            "the end of seed 0's first period",
            proc=proc,
        )
        # the cluster's processes are the session of `ray start` (ray_up.sh); the launcher's
        # own process is not one of them
        ray_session = int(Path(os.environ["DACORL_RAY_PID_FILE"]).read_text())
        members = session_members(ray_session)
        assert proc.pid not in members
        (worker,) = [pid for pid in members if open_files_under(pid, run0)]
        os.kill(worker, signal.SIGKILL)
        out = finish(proc, timeout=900)
    finally:
        proc.kill()
    # the job ran again, in another worker process of the cluster
    pids = {int(p) for p in re.findall(r"\(_run_job pid=(\d+)(?:, ip=[^)]*)?\)", out)}
    assert worker in pids and len(pids) >= 3, sorted(pids)  # killed, its retry, seed 1's
    result = summary(run0)
    assert result["resumed_parts"] == 1
    ((period, iteration, part),) = resumes(run0)
    assert part == 1 and (period - 1) * 100 + iteration >= 100  # from its checkpoint
    assert_same_result(result, medium_reference)
    other = summary(sweep / "1_navigation_type1_dacorl_seed1")  # untouched, uninterrupted
    assert (
        other["seed"] == 1
        and other["resumed_parts"] == 0
        and not resumes(sweep / "1_navigation_type1_dacorl_seed1")
    )
