"""The analysis package: experiment sweeps, run loading, tables (golden), figures, detection."""

from __future__ import annotations

import csv
import itertools
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from analysis.__main__ import main as analysis_main
from analysis.detection import DetectionStudy, compose_env_defaults, detection_results
from analysis.load import load_runs, parse_run, run_metrics
from analysis.stats import Cell, make_cell
from analysis.style import ENVS

REPO = Path(__file__).resolve().parents[2]
FIXTURES = REPO / "tests" / "fixtures"
RUNS = FIXTURES / "runs"
GOLDEN = FIXTURES / "golden" / "tables"
PARTIAL = "table1_navigation/smoke/navigation_type1/dacorl/seed2"

# experiment -> (swept key -> values, runs)
EXPERIMENTS = {
    "table1_navigation": (
        {
            "env": "navigation_type1,navigation_type2,navigation_type3",
            "method": "naive,crlunsup_ewc,cdkd,llirl,dacorl,oracle",
            "seed": "0,1,2,3,4",
        },
        90,
    ),
    "table2_mujoco": (
        {
            "env": "hopper,halfcheetah,ant",
            "method": "naive,crlunsup_ewc,cdkd,llirl,dacorl,oracle",
            "seed": "0,1,2,3,4",
        },
        90,
    ),
    "table3_contexts_type1": (None, 40),
    "table3_contexts_type2": (None, 40),
    "table3_contexts_type3": (None, 40),
    "fig7_head_init": (
        {
            "env": "navigation_type1,navigation_type2,navigation_type3",
            "head_init": "random,random_head,nearest_head",
            "seed": "0,1,2,3,4",
        },
        45,
    ),
    # the swept key (context.sigma or method.kd_lambda) is given on the command line
    "sensitivity_type1": ({"seed": "0,1"}, 2),
}


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory, warm_cache) -> Path:
    """One cache for the module, the detection results (Table VII) already in it."""
    return warm_cache(tmp_path_factory.mktemp("analysis-cache"))


@pytest.fixture(scope="module")
def tables_out(tmp_path_factory, cache_dir) -> Path:
    out = tmp_path_factory.mktemp("tables")
    assert (
        analysis_main(["tables", "--runs", str(RUNS), "--out", str(out), "--cache", str(cache_dir)])
        == 0
    )
    return out


# -- experiment configs ------------------------------------------------------------------------
def _compose(overrides: list[str]):
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from dacorl.config import register_configs

    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        return compose("config", overrides=overrides, return_hydra_config=True)


def _option_exists(key: str, value: str) -> bool:
    return (
        key not in ("env", "method", "head_init")
        or (REPO / "conf" / key / f"{value}.yaml").exists()
    )


@pytest.mark.parametrize("name", sorted(EXPERIMENTS))
def test_experiment_config_sweeps_what_its_item_needs(name):
    from omegaconf import OmegaConf

    from dacorl.config import validate

    assert (REPO / "conf/experiment" / f"{name}.yaml").exists()
    cfg = _compose([f"+experiment={name}"])
    params = {k: str(v) for k, v in cfg.hydra.sweeper.params.items()}
    expected, runs = EXPERIMENTS[name]
    if expected is not None:
        assert params == expected
    else:  # Table III: DaCoRL on one env, alphas x 5 seeds, every alpha distinct
        alphas = params["context.alpha"].split(",")
        assert len(set(alphas)) == len(alphas) and params["seed"] == "0,1,2,3,4"
        assert cfg.method.name == "dacorl" and cfg.env.name == f"navigation_type{name[-1]}"
    values = {k: v.split(",") for k, v in params.items()}
    assert math.prod(len(v) for v in values.values()) == runs
    assert cfg.protocol.name == "paper"  # the paper's protocol unless overridden
    assert cfg.hydra.sweep.dir == f"outputs/{name}"
    assert _compose([f"+experiment={name}", "protocol=smoke"]).protocol.name == "smoke"

    # every value of every swept key composes into a valid job (one key varied at a time,
    # the others at their first value), and the job lands in its own subdir
    subdirs, jobs = set(), set()
    for key, vals in values.items():
        for v in vals:
            job = {k: vs[0] for k, vs in values.items()} | {key: v}
            if not all(_option_exists(k, x) for k, x in job.items()):
                continue  # an env or method still being added
            jobs.add(tuple(sorted(job.items())))
            c = _compose(
                [f"+experiment={name}", "protocol=smoke", *[f"{k}={x}" for k, x in job.items()]]
            )
            validate(c)
            sel = OmegaConf.select
            for k, x in job.items():
                got = sel(c, f"{k}.name") if k in ("env", "method", "head_init") else sel(c, k)
                assert str(got) == x or float(got) == float(x)
            subdirs.add(c.hydra.sweep.subdir)
            assert c.hydra.sweep.subdir.startswith("smoke/")
    assert jobs and len(subdirs) == len(jobs)  # no two jobs share a run directory


def test_tiny_real_sweep_writes_where_the_analysis_looks(tmp_path):
    cmd = [
        sys.executable,
        "launch/train.py",
        "-m",
        "+experiment=table1_navigation",
        "protocol=smoke",
        "tasks.num_tasks=2",
        "tasks.num_unseen=2",
        "protocol.iterations_per_task=2",
        "protocol.eval_every=1",
        "eval.episodes=1",
        "eval.generalization_episodes=1",
        "progress=false",
        "env=navigation_type1",
        "method=naive",
        "seed=0,1",
        f"hydra.sweep.dir={tmp_path}",
    ]
    if "rerun" in _compose([]).tracking:
        cmd.append("tracking.rerun=false")  # a run.rrd is not needed here
    subprocess.run(cmd, cwd=REPO, check=True, capture_output=True)
    for s in (0, 1):
        assert (tmp_path / f"smoke/navigation_type1/naive/seed{s}/summary.json").exists()
    rs = load_runs(tmp_path)
    assert sorted(rs.runs["seed"]) == [0, 1]
    assert set(rs.runs["protocol"]) == {"smoke"} and not rs.runs["partial"].any()
    assert (rs.runs["num_tasks"] == 2).all()


# -- loading ----------------------------------------------------------------------------------
def test_metrics_from_the_mcap_records_equal_the_summary():
    checked = 0
    for d in sorted(RUNS.rglob("summary.json")):
        rec = parse_run(d.parent, "x")
        summary = json.loads(d.read_text())
        rec.summary = None  # derive everything from the records alone
        m = run_metrics(rec)
        for k in ("R_bar_ave", "forgetting", "initial_performance", "num_contexts", "ari"):
            assert m[k] == pytest.approx(summary[k], nan_ok=True), (d, k)
        assert m["episodes_policy_learning"] == summary["episodes"]["policy_learning"]
        checked += 1
    assert checked >= 30


def test_partial_run_is_read_up_to_its_cut_and_flagged():
    rs = load_runs(RUNS)
    row = rs.runs.set_index("path").loc[PARTIAL]
    assert row["partial"] and row["truncated"] and not row["finished"]
    full = rs.runs.set_index("path").loc[
        PARTIAL.replace("seed2", "seed1").replace(
            "table1_navigation/smoke/navigation_type1/dacorl",
            "fig7_head_init/smoke/navigation_type1/nearest_head",
        )
    ]
    assert 0 < row["iterations_done"] < full["iterations_done"]
    assert np.isfinite(row["R_bar_ave"]) and math.isnan(row["generalization"])
    # duplicates (fig7's nearest_head = table1's DaCoRL runs) are counted once
    assert len(rs.duplicates) == 2
    assert rs.runs["path"].is_unique
    curves = rs.curves()
    assert len(curves[curves["path"] == PARTIAL]) == len(rs.record(PARTIAL).r_ave) > 0


def test_cache_is_reused_and_invalidated(tmp_path):
    src = RUNS / "table1_navigation/smoke/navigation_type2/naive/seed0"
    run = tmp_path / "runs/a"
    shutil.copytree(src, run)
    first = load_runs(tmp_path / "runs", cache_dir=tmp_path / "cache")
    assert (tmp_path / "cache").exists()
    again = load_runs(tmp_path / "runs", cache_dir=tmp_path / "cache")
    assert again.runs.equals(first.runs)
    # a run that finishes later (summary.json appears / changes) is parsed afresh
    (run / "summary.json").unlink()
    (run / "metrics.mcap").write_bytes((run / "metrics.mcap").read_bytes()[:3000])
    after = load_runs(tmp_path / "runs", cache_dir=tmp_path / "cache")
    assert after.runs["partial"].iloc[0] and not first.runs["partial"].iloc[0]


# -- tables -----------------------------------------------------------------------------------
def test_tables_match_the_golden_output(tables_out, cache_dir, tmp_path):
    golden = sorted(p.name for p in GOLDEN.iterdir() if not p.name.startswith("."))
    ours = sorted(p.name for p in tables_out.iterdir() if not p.name.startswith("."))
    assert ours == golden
    assert {f"table{i}.{e}" for i in range(1, 9) for e in ("md", "tex", "csv")} <= set(ours)
    for name in golden:
        assert (tables_out / name).read_text() == (GOLDEN / name).read_text(), name
    # from the warm cache: the very same bytes
    again = tmp_path / "again"
    analysis_main(["tables", "--runs", str(RUNS), "--out", str(again), "--cache", str(cache_dir)])
    for name in golden:
        assert (again / name).read_text() == (GOLDEN / name).read_text(), name


def _csv(path: Path) -> dict[tuple[str, str], dict]:
    with open(path) as f:
        return {(r["row"], r["column"]): r for r in csv.DictReader(f)}


def test_cells_carry_seeds_ci_paper_values_and_flags(tables_out):
    t1 = _csv(tables_out / "table1.csv")
    cell = t1[("dacorl", "navigation_type1")]
    assert cell["n"] == "3" and cell["seeds"] == "0;1;2" and cell["partial_runs"] == "1"
    assert float(cell["ci95_low"]) <= float(cell["mean"]) <= float(cell["ci95_high"])
    assert cell["paper_mean"] == "-11.93" and cell["paper_std"] == "0.43"
    rs = load_runs(RUNS).runs
    default_alpha = compose_env_defaults(["navigation_type1"])["navigation_type1"]["context"]
    sel = rs[
        (rs.env == "navigation_type1")
        & (rs.method == "dacorl")
        & (rs.head_init == "nearest_head")
        & (rs.alpha == default_alpha["alpha"])
    ]
    assert float(cell["mean"]) == pytest.approx(sel["R_bar_ave"].mean(), rel=1e-5)
    assert float(cell["std"]) == pytest.approx(sel["R_bar_ave"].std(ddof=1), rel=1e-4)
    # the interval is the Student t interval of the mean (analysis/stats.py)
    from analysis.stats import t_interval

    lo, hi = t_interval(sel["R_bar_ave"])
    assert float(cell["ci95_low"]) == pytest.approx(lo, rel=1e-4)
    assert float(cell["ci95_high"]) == pytest.approx(hi, rel=1e-4)
    md = (tables_out / "table1.md").read_text()
    assert "†" in md and PARTIAL in md and "-11.93 ± 0.43" in md
    # the best non-Oracle value of each column is bold, in Markdown and LaTeX
    for env in ("navigation_type1", "navigation_type2", "navigation_type3"):
        best = max(
            (r for (m, e), r in t1.items() if e == env and m != "oracle"),
            key=lambda r: float(r["mean"]),
        )
        value, _, n = best["ours"].partition(" (n=")  # the bold is the value, not its n
        assert f"**{value}**" + (f" (n={n}" if n else "") in md.replace(" †", "")
    assert "\\toprule" in (tables_out / "table1.tex").read_text()


def test_missing_cells_are_shown_and_their_sweeps_listed(tables_out):
    t2 = _csv(tables_out / "table2.csv")
    assert all(r["n"] == "0" and r["ours"] == "missing" for r in t2.values())
    missing = (tables_out / "missing.txt").read_text()
    assert (
        "python launch/train.py -m +experiment=table2_mujoco protocol=smoke "
        "env=hopper,halfcheetah,ant method=naive,crlunsup_ewc,cdkd,llirl,dacorl,oracle"
    ) in missing
    assert "+experiment=table3_contexts_type1" in missing
    assert "*missing*" in (tables_out / "table2.md").read_text()


def test_table7_and_table3_agree_with_detection(tables_out, cache_dir):
    iv = detection_results(list(ENVS), cache_dir)["intervals"]
    with open(tables_out / "table7.csv") as f:
        rows = list(csv.DictReader(f))
    t7 = {(r["row"], r["column"], r["seed"]): r for r in rows}
    assert t7[("1", "navigation_type1", "0")]["paper_high"] == "0.005"
    for (k, env, seed), r in t7.items():  # every seed's range, as detection found it
        got = iv[env][seed].get(k)
        assert ([float(r["alpha_low"]), float(r["alpha_high"])] if r["alpha_low"] else None) == got
        assert (got is None) == (r["width_decades"] == "")
    md = (tables_out / "table7.md").read_text()
    assert "decades" in md and "paper's grid" in md
    t3 = (tables_out / "table3.md").read_text()
    assert "| 8 |" in t3 and "K_T" in t3
    # a row of its own for runs past the paper's rows; no run there reads "no runs"
    assert "| ≥9 | no runs |" in t3 and "missing* | no runs" not in t3


# -- detection --------------------------------------------------------------------------------
def test_detection_alone_replays_the_runs_context_assignments(cache_dir):
    defaults = detection_results(list(ENVS), cache_dir)["defaults"]
    rs = load_runs(RUNS)
    checked, studies = 0, {}
    for rec in rs.records:
        c = rec.config
        if c["method"]["name"] != "dacorl" or not rec.finished:
            continue
        key = (c["env"]["name"], int(c["seed"]), c["tasks"]["num_tasks"])
        if key not in studies:
            studies[key] = DetectionStudy(defaults[key[0]], key[1], num_tasks=key[2])
        # the run's own detector setting (the env default may have moved since it ran)
        study = studies[key].with_sigma(float(c["context"]["sigma"]))
        det = study.detect(float(c["context"]["alpha"]))
        assert det.assignments.tolist() == rec.summary["context_assignments"], rec.path
        checked += 1
    assert checked >= 10


def test_bisection_finds_the_full_grid_intervals(cache_dir):
    # the paper's linear grid up to 0.6 (the log grid: tests/test_detection_intervals.py)
    from analysis.detection import linear_grid

    defaults = detection_results(list(ENVS), cache_dir)["defaults"]
    study = DetectionStudy(defaults["navigation_type1"], 1)
    grid = linear_grid(0.6)
    fast = study.intervals(grid=grid)
    full = DetectionStudy(defaults["navigation_type1"], 1).intervals_full_grid(grid=grid)
    assert fast == full
    ks = sorted(fast)
    assert ks[0] == 1 and fast[1][0] == 0.0 and len(ks) >= 3
    for a, b in itertools.pairwise(ks):  # adjacent intervals, no gaps
        assert round(fast[b][0] - fast[a][1], 6) == 0.001


def test_a_study_under_another_sigma_equals_a_fresh_one(cache_dir):
    import copy

    defaults = detection_results(list(ENVS), cache_dir)["defaults"]
    d = copy.deepcopy(defaults["navigation_type1"])
    sigma0, alpha0 = float(d["context"]["sigma"]), float(d["context"]["alpha"])
    base = DetectionStudy(d, 1)
    d["context"]["sigma"] = sigma0 / 2
    fresh = DetectionStudy(d, 1)
    moved = base.with_sigma(sigma0 / 2)
    # the copy leaves the original as it was
    assert moved.sigma == sigma0 / 2 and base.sigma == sigma0
    for alpha in (alpha0, 0.1, 0.5, 0.9):
        assert moved.detect(alpha).assignments.tolist() == fresh.detect(alpha).assignments.tolist()
    # the smaller sigma opens more contexts than the original at the same alpha
    assert moved.detect(alpha0).num_contexts > base.detect(alpha0).num_contexts


# -- statistics and figures -------------------------------------------------------------------
def test_cell_statistics():
    c = make_cell(
        [3.0, 1.0, float("nan"), 2.0],
        [2, 0, 5, 1],
        [False, True, False, False],
        ["c", "a", "x", "b"],
    )
    assert c.values == (1.0, 2.0, 3.0) and c.seeds == (0, 1, 2) and c.partial == 1
    assert c.partial_paths == ("a",)
    assert c.mean == 2.0 and c.std == pytest.approx(np.std([1, 2, 3], ddof=1))
    lo, hi = c.ci95()  # the t interval: wider than the runs at n = 3
    assert lo < 1.0 < 2.0 < 3.0 < hi and (lo + hi) / 2 == pytest.approx(2.0)
    assert all(math.isnan(x) for x in Cell((4.0,), (0,)).ci95())  # one run: no interval


def test_a_one_seed_cell_prints_n_not_a_zero_std():
    from analysis.tables import Table, _text

    t = Table(2, "c", "l", "Task", [], [], {}, {}, "quick")
    assert _text(t, Cell((4.0,), (0,)), tex=False) == "4.00 (n=1)"
    assert _text(t, Cell((4.0,), (0,)), tex=True, bold=True) == "$\\mathbf{4.00}$ ($n{=}1$)"
    # sample std; a cell with fewer (or more) runs than the paper's five says its n
    assert _text(t, Cell((3.0, 5.0), (0, 1)), tex=False) == "4.00 ± 1.41 (n=2)"
    five = Cell((1.0, 2.0, 3.0, 4.0, 5.0), (0, 1, 2, 3, 4))
    assert _text(t, five, tex=False) == "3.00 ± 1.58"
    assert _text(t, five, tex=True) == "$3.00\\pm1.58$"
    assert _text(t, Cell((3.0, 5.0, 4.0), (0, 1, 2)), tex=True) == "$4.00\\pm1.00$ ($n{=}3$)"


def test_figures_are_written(tmp_path, cache_dir):
    out = tmp_path / "figs"
    assert (
        analysis_main(
            ["figures", "--runs", str(RUNS), "--out", str(out), "--cache", str(cache_dir)]
        )
        == 0
    )
    names = [f"fig{i}" for i in range(3, 11)] + ["performance_profile", "aggregate_intervals"]
    for name in names:
        for ext in ("pdf", "png"):
            p = out / f"{name}.{ext}"
            assert p.stat().st_size > 5000, p
    assert b"CreationDate" not in (out / "fig3.pdf").read_bytes()
    # every caption says the protocol, the runs per curve with their seeds, and the tasks
    captions = (out / "captions.md").read_text()
    for name in (
        "fig3",
        "fig4",
        "fig5",
        "fig6",
        "fig7",
        "fig9",
        "performance_profile",
        "aggregate_intervals",
    ):
        line = next(x for x in captions.splitlines() if x.startswith(f"- **{name}**"))
        assert "protocol smoke" in line, name
        if name not in ("fig5", "fig6"):  # the fixtures have no MuJoCo runs: "no runs"
            assert "n=" in line and "seed" in line, name
    assert "no runs" in next(x for x in captions.splitlines() if x.startswith("- **fig5**"))
    # the fixtures run 3 of the 50 tasks of tasks.seed 0
    assert "protocol smoke; tasks.seed 0, the first 3 of 50 tasks;" in captions
