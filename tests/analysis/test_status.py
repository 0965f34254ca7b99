import shlex
import shutil

from analysis.status import sweep_status

TINY = [
    "+experiment=table1_navigation",
    "protocol=smoke",
    "env=navigation_type1",
    "method=dacorl,naive",
    "seed=0",
    "tasks.num_tasks=2",
    "protocol.iterations_per_task=2",
    "protocol.eval_every=2",
    "eval.episodes=1",
    "eval.generalization_episodes=1",
    "tracking.rerun=false",
]


def test_sweep_index_lists_done_interrupted_missing_and_the_command_fills_it(run_train, tmp_path):
    run_train("-m", *TINY, f"hydra.sweep.dir={tmp_path}")
    jobs, cmd = sweep_status(tmp_path)
    assert [j.state for j in jobs] == ["done", "done"] and cmd == ""
    naive = next(j for j in jobs if "method=naive" in j.overrides).run_dir
    shutil.rmtree(naive)
    jobs, cmd = sweep_status(tmp_path)
    assert sorted(j.state for j in jobs) == ["done", "missing"]
    assert "resume=true" in cmd and f"hydra.sweep.dir={tmp_path}" in cmd
    run_train(*shlex.split(cmd)[2:])  # the printed command, as a user would paste it
    jobs, cmd = sweep_status(tmp_path)
    assert [j.state for j in jobs] == ["done", "done"] and cmd == ""
