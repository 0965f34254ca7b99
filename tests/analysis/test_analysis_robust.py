"""The analysis on a real, messy tree (issue 16, group 10): a sweep given on the command line,
a finished run without its record, a bad summary. A run the analysis cannot read is listed with
its path and reason and left out; nothing stops the analysis."""

from __future__ import annotations

import ast
import csv
import json
import shutil
from pathlib import Path

import pytest

from analysis.__main__ import main as analysis_main
from analysis.load import load_runs

REPO = Path(__file__).resolve().parents[2]
RUNS = REPO / "tests" / "fixtures" / "runs"
NAIVE = "table1_navigation/smoke/navigation_type1/naive/seed0"
DACORL = "table1_navigation/smoke/navigation_type1/dacorl/seed0"
TINY = [
    "protocol=smoke",
    "env=navigation_type1",
    "tasks.num_tasks=2",
    "protocol.iterations_per_task=2",
    "protocol.eval_every=2",
    "eval.episodes=1",
    "eval.generalization_episodes=1",
    "tracking.rerun=false",
    "progress=false",
]


@pytest.fixture(scope="module")
def cache(tmp_path_factory, warm_cache) -> str:
    """One cache for the module, the detection results (Table VII) already in it."""
    return str(warm_cache(tmp_path_factory.mktemp("cache")))


def _summary() -> dict:
    return json.loads((RUNS / NAIVE / "summary.json").read_text())


def _rows(path: Path) -> dict[str, dict]:
    with open(path) as f:
        return {r["path"]: r for r in csv.DictReader(f)}


# -- analysis status --------------------------------------------------------------------------
def test_status_of_a_sweep_given_on_the_command_line(run_train, tmp_path, capsys):
    """No +experiment: the sweep's params are all on the command line, and multirun.yaml has
    no hydra.sweeper.params (it crashed with a ValueError)."""
    sweep = tmp_path / "sweep"
    run_train("-m", *TINY, "method=naive", "seed=0,1", f"hydra.sweep.dir={sweep}")
    assert analysis_main(["status", str(sweep)]) == 0
    out = capsys.readouterr().out
    assert "done         0_navigation_type1_naive_seed0" in out
    assert "done         1_navigation_type1_naive_seed1" in out and "2 done of 2 jobs" in out
    shutil.rmtree(sweep / "1_navigation_type1_naive_seed1")
    (sweep / "0_navigation_type1_naive_seed0" / "summary.json").write_text("[1, 2]")
    assert analysis_main(["status", str(sweep)]) == 0
    out = capsys.readouterr().out
    assert "broken       0_navigation_type1_naive_seed0  summary.json: the summary is a list" in out
    assert "missing      1_navigation_type1_naive_seed1" in out
    assert "resume=true" in out and "seed=0,1" in out


def test_status_expands_sweeps_as_hydra_does(tmp_path):
    """range() sweeps, and a command-line list replacing the experiment's in place (job
    numbers follow Hydra's order)."""
    from omegaconf import OmegaConf

    from analysis.status import _job_overrides

    mr = tmp_path / "multirun.yaml"
    OmegaConf.save(
        {
            "hydra": {
                "sweeper": {"params": {"env": "a,b", "method": "x,y"}},
                "overrides": {
                    "task": ["+experiment=e", "method=z", "seed=range(0,2)"],
                    "hydra": [],
                },
            }
        },
        mr,
    )
    assert _job_overrides(mr) == [
        ["env=a", "method=z", "+experiment=e", "seed=0"],
        ["env=a", "method=z", "+experiment=e", "seed=1"],
        ["env=b", "method=z", "+experiment=e", "seed=0"],
        ["env=b", "method=z", "+experiment=e", "seed=1"],
    ]


def test_status_of_a_directory_that_is_no_sweep_is_one_line(tmp_path, capsys):
    assert analysis_main(["status", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "not a Hydra sweep directory" in err


# -- a finished run without metrics.mcap --------------------------------------------------------
def test_tables_read_a_finished_run_that_has_only_its_summary(tmp_path, cache):
    """It crashed with TypeError int(None): the config rebuilt from the summary had no
    tasks.num_tasks. The summary gives it (one true context per task), and the iterations
    per task."""
    runs = tmp_path / "runs"
    shutil.copytree(RUNS / NAIVE, runs / NAIVE)
    (runs / NAIVE / "metrics.mcap").unlink()
    out = tmp_path / "out"
    assert analysis_main(["tables", "--runs", str(runs), "--out", str(out), "--cache", cache]) == 0
    row = _rows(out / "runs.csv")[NAIVE]
    s = _summary()
    assert row["status"] == "complete" and row["partial"] == "False"
    assert int(row["num_tasks"]) == len(s["true_contexts"])
    assert int(row["iterations_per_task"]) * len(s["true_contexts"]) == s["iterations"]
    assert float(row["R_bar_ave"]) == pytest.approx(s["R_bar_ave"], rel=1e-5)
    assert (
        analysis_main(
            ["figures", "--runs", str(runs), "--out", str(tmp_path / "figs"), "--cache", cache]
        )
        == 0
    )


# -- bad summaries ------------------------------------------------------------------------------
def _bad(kind: str) -> str:
    s = _summary()
    if kind == "a list":
        return json.dumps([s])
    if kind == "invalid JSON":
        return json.dumps(s)[:-40]
    if kind == "a mistyped key":
        s["R_bar_ave"] = "high"
    elif kind == "a missing key":
        del s["episodes"]
    elif kind == "a mistyped nested key":
        s["transfer_matrix"][0][0] = None
    elif kind == "a boolean for an integer":
        s["num_contexts"] = True
    return json.dumps(s)


REASONS = {
    "a list": "the summary is a list, not an object",
    "invalid JSON": "summary.json: not valid JSON (JSONDecodeError",
    "a mistyped key": "summary key 'R_bar_ave' is a string, not a number",
    "a missing key": "the summary lacks 'episodes'",
    "a mistyped nested key": "summary key 'transfer_matrix' is a list, not a list of "
    "lists of numbers",
    "a boolean for an integer": "summary key 'num_contexts' is a boolean, not an integer",
}


@pytest.mark.parametrize("kind", sorted(REASONS))
def test_a_bad_summary_is_listed_with_its_reason_and_skipped(kind, tmp_path, capsys, cache):
    """A summary-only run whose summary.json is not what dacorl/summary.py writes: a list or
    a wrong type stopped the analysis with an error naming no path, invalid JSON was taken for
    a run just started, missing keys for a complete run."""
    runs = tmp_path / "runs"
    shutil.copytree(RUNS / DACORL, runs / DACORL)
    (runs / NAIVE).mkdir(parents=True)
    (runs / NAIVE / "summary.json").write_text(_bad(kind))
    rs = load_runs(runs)
    assert list(rs.runs["path"]) == [DACORL] and rs.unreadable == []
    [(path, why)] = rs.broken
    assert path == NAIVE and REASONS[kind] in why
    out = tmp_path / "out"
    assert analysis_main(["tables", "--runs", str(runs), "--out", str(out), "--cache", cache]) == 0
    assert list(_rows(out / "runs.csv")) == [DACORL]
    missing = (out / "missing.txt").read_text()
    assert "1 run directory(ies) cannot be read and were left out:" in missing
    assert f"  {NAIVE}: " in missing and REASONS[kind] in missing
    capsys.readouterr()
    assert (
        analysis_main(
            ["export", "--runs", str(runs), "--out", str(tmp_path / "results"), "--cache", cache]
        )
        == 0
    )
    err = capsys.readouterr().err
    assert f"skipped: {runs / NAIVE}: " in err and REASONS[kind] in err


def test_a_record_whose_summary_lacks_keys_is_broken_not_complete(tmp_path):
    """The /summary record of metrics.mcap is checked like summary.json: with keys missing
    (here, every key but two) the run was reported complete."""
    import yaml

    from dacorl.tracking.mcap_sink import McapSink

    run = tmp_path / "runs" / "a"
    run.mkdir(parents=True)
    sink = McapSink(run / "metrics.mcap")
    cfg = {
        "env": {"name": "navigation_type1"},
        "method": {"name": "naive"},
        "seed": 0,
        "protocol": {"name": "smoke", "iterations_per_task": 1},
    }
    sink.metadata("config", {"yaml": yaml.safe_dump(cfg)})
    sink.log(
        "/test",
        {"global_iteration": 1, "period": 0, "iteration": 1, "returns": [-5.0], "R_ave": -5.0},
        1,
    )
    sink.log("/summary", {"R_bar_ave": -5.0, "git": {"commit": "x", "dirty": "false"}}, 2)
    sink.close()
    rs = load_runs(tmp_path / "runs")
    assert rs.runs.empty
    assert rs.broken == [
        (
            "a",
            "metrics.mcap: the /summary record: the summary lacks 'env', "
            "'method', 'seed', 'tasks_seed', 'protocol' and 21 more",
        )
    ]


def test_a_bad_summary_beside_a_cut_record_is_broken(tmp_path):
    """The record was cut before its /summary, so summary.json is the only summary; a bad one
    is not taken for a finished run (before: a partial run, or a crash)."""
    part = "table1_navigation/smoke/navigation_type1/dacorl/seed2"  # cut before its summary
    shutil.copytree(RUNS / part, tmp_path / "runs" / part)
    (tmp_path / "runs" / part / "summary.json").write_text('{"R_bar_ave": [1]}')
    rs = load_runs(tmp_path / "runs")
    assert rs.runs.empty and [p for p, _ in rs.broken] == [part]


def test_an_unreadable_file_in_one_run_does_not_stop_the_others(tmp_path):
    runs = tmp_path / "runs"
    shutil.copytree(RUNS / DACORL, runs / DACORL)
    (runs / NAIVE).mkdir(parents=True)
    (runs / NAIVE / "summary.json").write_bytes(b"\xff\xfe not text")
    rs = load_runs(runs)
    assert list(rs.runs["path"]) == [DACORL] and [p for p, _ in rs.broken] == [NAIVE]


# -- the schema is what dacorl/summary.py writes -----------------------------------------------
def _build_summary_keys() -> set[str]:
    tree = ast.parse((REPO / "dacorl" / "summary.py").read_text())
    fn = next(
        n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name == "build_summary"
    )
    ret = next(n for n in ast.walk(fn) if isinstance(n, ast.Return))
    assert isinstance(ret.value, ast.Dict)
    return {k.value for k in ret.value.keys if isinstance(k, ast.Constant)}


def test_the_summary_schema_is_what_build_summary_writes():
    from analysis.schema import EPISODE_KEYS, SUMMARY_KEYS, summary_problem
    from dacorl.run_state import RunState

    assert set(SUMMARY_KEYS) == _build_summary_keys()
    assert set(EPISODE_KEYS) == set(RunState.__dataclass_fields__["episodes"].default_factory())
    finished = sorted(RUNS.rglob("summary.json"))
    assert len(finished) >= 30
    for f in finished:  # every summary a run wrote passes
        assert summary_problem(json.loads(f.read_text())) is None, f
