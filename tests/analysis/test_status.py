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


def test_runs_of_earlier_launches_into_the_sweep_dir_are_listed(run_train, tmp_path, capsys):
    """Hydra rewrites multirun.yaml at every launch: a second launch into the same sweep
    directory (as the campaign's lanes do, one job each) must not hide the first one's runs,
    and an interrupted one gets the command that continues it."""
    import os

    from analysis.__main__ import main as analysis_main
    from analysis.status import earlier_launches

    run_train("-m", *TINY, f"hydra.sweep.dir={tmp_path}")  # dacorl and naive
    oracle = ["method=oracle" if o.startswith("method=") else o for o in TINY]
    run_train("-m", *oracle, f"hydra.sweep.dir={tmp_path}")
    jobs, cmd = sweep_status(tmp_path)
    assert [(j.overrides.count("method=oracle"), j.state) for j in jobs] == [(1, "done")]
    assert cmd == ""
    earlier = earlier_launches(tmp_path, {j.run_dir for j in jobs})
    methods = sorted(o for j in earlier for o in j.overrides if o.startswith("method="))
    assert methods == ["method=dacorl", "method=naive"]
    assert [j.state for j in earlier] == ["done", "done"]

    naive = next(j for j in earlier if "method=naive" in j.overrides).run_dir
    (naive / "summary.json").unlink()
    for f in naive.iterdir():  # untouched for an hour: interrupted, not running
        os.utime(f, (f.stat().st_mtime - 3600,) * 2)
    assert analysis_main(["status", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "2 run(s) of earlier launches" in out and "sweep complete" in out
    line = next(x for x in out.splitlines() if "to resume it:" in x)
    run_train(*shlex.split(line.split("to resume it: ", 1)[1])[2:])
    assert (naive / "summary.json").is_file()
    assert [j.state for j in earlier_launches(tmp_path, {jobs[0].run_dir})] == ["done", "done"]
