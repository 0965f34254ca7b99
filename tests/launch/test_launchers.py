"""Sweeps through the launcher plugins: joblib (local parallel, always), submitit_local and a
Ray started in the launcher's own process (``make test-scale``; skipped where the plugin is
not installed). The same launchers on real clusters (a SLURM controller, a ``ray start``
cluster; requeue, time limits, a killed worker): ``tests/cluster/``."""

import importlib.util
import json

import pytest

TINY = [
    "protocol=smoke",
    "tasks.num_tasks=2",
    "protocol.iterations_per_task=2",
    "protocol.eval_every=2",
    "eval.episodes=1",
    "eval.generalization_episodes=1",
    "tracking.rerun=false",
    "seed=0,1",
]


def has(module: str) -> bool:
    return importlib.util.find_spec(module) is not None


def check_two_runs(sweep):
    runs = sorted(sweep.glob("*/summary.json"))
    assert len(runs) == 2
    assert sorted(json.loads(p.read_text())["seed"] for p in runs) == [0, 1]


def test_local_parallel_joblib_sweep(run_train, tmp_path):
    run_train(
        "-m",
        "hydra/launcher=local",
        "hydra.launcher.n_jobs=2",
        *TINY,
        f"hydra.sweep.dir={tmp_path}",
    )
    check_two_runs(tmp_path)


@pytest.mark.scale
@pytest.mark.skipif(
    not has("hydra_plugins.hydra_submitit_launcher"), reason="hydra-submitit-launcher not installed"
)
def test_submitit_local_sweep(run_train, tmp_path):
    run_train(
        "-m",
        "hydra/launcher=submitit_local_1cpu",
        "hydra.launcher.timeout_min=10",
        *TINY,
        f"hydra.sweep.dir={tmp_path}",
        timeout=600,
    )
    check_two_runs(tmp_path)


@pytest.mark.scale
@pytest.mark.skipif(
    not has("hydra_plugins.hydra_ray_launcher"),
    reason="the ray extra is not installed (pip install -e '.[ray]')",
)
def test_local_ray_sweep(run_train, tmp_path):
    run_train("-m", "hydra/launcher=ray", *TINY, f"hydra.sweep.dir={tmp_path}", timeout=900)
    check_two_runs(tmp_path)
