import json

import numpy as np
import pytest

from dacorl.tracking import read_mcap

SUMMARY_KEYS = {
    "env",
    "method",
    "seed",
    "R_bar_ave",
    "R_ave",
    "eval_iterations",
    "transfer_matrix",
    "forgetting",
    "initial_performance",
    "generalization",
    "num_contexts",
    "context_assignments",
    "true_contexts",
    "ari",
    "episodes",
    "env_steps",
    "iterations",
    "wall_time_s",
}


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    from support import train

    run_dir = tmp_path_factory.mktemp("smoke") / "run"
    proc = train("protocol=smoke", "seed=3", f"hydra.run.dir={run_dir}")
    return run_dir, proc


def test_smoke_run_writes_summary_with_all_keys(smoke_run):
    run_dir, proc = smoke_run
    s = json.loads((run_dir / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(s)
    T, ipt, every = 6, 4, 2
    assert (s["env"], s["method"], s["seed"]) == ("navigation_type1", "dacorl", 3)
    assert len(s["R_ave"]) == T * ipt // every
    assert s["eval_iterations"] == list(range(every, T * ipt + 1, every))
    assert s["R_bar_ave"] == pytest.approx(np.mean(s["R_ave"]))
    R = np.array(s["transfer_matrix"])
    assert R.shape == (T, T) and np.isfinite(R).all()
    assert s["forgetting"] == pytest.approx(np.mean(np.diag(R) - R[:, -1]))
    assert len(s["context_assignments"]) == T and len(s["true_contexts"]) == T
    assert s["num_contexts"] == len(set(s["context_assignments"]))
    assert -1 <= s["ari"] <= 1 and np.isfinite(s["generalization"])
    assert s["episodes"]["context_detection"] == T * 16
    assert s["episodes"]["policy_learning"] == T * ipt * 16
    assert s["episodes"]["evaluation"] == len(s["R_ave"]) * T * 2 + 6 * 4
    assert s["iterations"] == T * ipt and 0 < s["env_steps"] <= T * ipt * 16 * 100
    # the run's first lines say which protocol runs and what the paper uses
    log = (run_dir / "train.log").read_text().splitlines()
    assert "protocol=smoke" in log[0] and "paper" in log[0]


def test_mcap_record_matches_the_summary(smoke_run):
    run_dir, _ = smoke_run
    topics, meta = read_mcap(run_dir / "metrics.mcap")
    s = json.loads((run_dir / "summary.json").read_text())
    assert [r["R_ave"] for r in topics["/test"]] == s["R_ave"]
    assert [r["global_iteration"] for r in topics["/test"]] == s["eval_iterations"]
    assert len(topics["/train"]) == s["iterations"]
    assert [r["global_iteration"] for r in topics["/train"]] == list(range(1, 25))
    assert {"train_return", "loss_rl", "loss_total"} <= set(topics["/train"][0])
    assert "loss_distill" in topics["/train"][-1]  # distillation from the second period on
    assert [r["context"] for r in topics["/period"]] == s["context_assignments"]
    assert topics["/period"][-1]["num_contexts"] == s["num_contexts"]
    assert len(topics["/test"][0]["returns"]) == 6
    assert topics["/summary"][0]["R_bar_ave"] == s["R_bar_ave"]
    assert "method: dacorl" in meta["config"]["yaml"].replace("name: dacorl", "method: dacorl")
    assert {"torch", "mujoco", "python"} <= set(meta["versions"])
    assert "commit" in meta["git"]


def test_progress_bar_stays_out_of_the_log(smoke_run):
    run_dir, proc = smoke_run
    assert "it/s" not in (run_dir / "train.log").read_text()


def test_basic_launcher_sweep_writes_one_run_dir_per_job(run_train, tmp_path):
    sweep = tmp_path / "sweep"
    run_train(
        "-m",
        "env=navigation_type1,navigation_type2",
        "method=dacorl,naive",
        "seed=0,1",
        "protocol=smoke",
        "tasks.num_tasks=2",
        "protocol.iterations_per_task=2",
        "protocol.eval_every=2",
        "eval.episodes=1",
        "eval.generalization_episodes=1",
        f"hydra.sweep.dir={sweep}",
    )
    runs = sorted(p.parent for p in sweep.glob("*/summary.json"))
    assert len(runs) == 8
    seen = {
        (
            json.loads((r / "summary.json").read_text())["env"],
            json.loads((r / "summary.json").read_text())["method"],
            json.loads((r / "summary.json").read_text())["seed"],
        )
        for r in runs
    }
    assert len(seen) == 8


def test_same_seed_same_result_other_seed_other_result(run_train, tmp_path):
    args = ["protocol=smoke", "tasks.num_tasks=2", "eval.generalization_episodes=2"]
    out = []
    for i, seed in enumerate([5, 5, 6]):
        d = tmp_path / f"r{i}"
        run_train(*args, f"seed={seed}", f"hydra.run.dir={d}")
        out.append(json.loads((d / "summary.json").read_text()))
    assert out[0]["R_ave"] == out[1]["R_ave"]
    assert out[0]["transfer_matrix"] == out[1]["transfer_matrix"]
    assert out[0]["R_ave"] != out[2]["R_ave"]
    assert out[0]["true_contexts"] == out[2]["true_contexts"]  # same tasks.seed, same tasks
