"""Runs whose overrides make them variants of their cell's experiment stay out of the main
tables (analysis/departures.py), and runs of one cell and seed that differ are never averaged."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import pandas as pd
from support import smoke_dirs

from analysis.__main__ import main as analysis_main
from analysis.departures import departures, keys, only, read_overrides
from analysis.inputs import Context

REPO = Path(__file__).resolve().parents[2]
DACORL_T1 = REPO / "tests/fixtures/runs/table1_navigation/smoke/navigation_type1/dacorl"


def test_only_overrides_that_change_what_a_run_computes_are_departures():
    placing = [
        "env=navigation_type1",
        "method=dacorl",
        "protocol=paper",
        "head_init=random",
        "seed=3",
        "tasks.seed=0",
        "tasks.num_tasks=10",
        "+experiment=table1_navigation",
        "resume=True",
        "progress=false",
        "tracking.rerun=false",
        "hydra.launcher.n_jobs=1",
        "hydra/launcher=local",
        "context.alpha=0.01",  # DaCoRL's alpha places it (Table III)
    ]
    assert departures(placing, "dacorl") == ""
    assert departures(None, "dacorl") == ""
    got = departures([*placing, "algo.lr=0.01", "+context.sigma=0.1"], "dacorl")
    assert got == "algo.lr=0.01 context.sigma=0.1"  # sorted, without Hydra's '+'
    assert keys(got) == {"algo.lr", "context.sigma"}
    # CDKD's alpha sets its number of contexts: for it, alpha is a departure
    assert departures(["context.alpha=0.01"], "cdkd") == "context.alpha=0.01"
    assert departures(["protocol.iterations_per_task=5"], "naive") != ""
    assert only("context.sigma=0.1 method.kd_lambda=0.5", ("context.sigma", "method.kd_lambda"))
    assert not only("context.sigma=0.1 algo.lr=0.1", ("context.sigma", "method.kd_lambda"))
    assert only("", ())


def test_overrides_are_read_as_plain_yaml(tmp_path):
    meta = {"config": {"yaml": "seed: 0\n", "overrides_yaml": "- algo.lr=0.1\n"}}
    assert read_overrides(tmp_path, meta) == ["algo.lr=0.1"]  # the MCAP's copy
    (tmp_path / ".hydra").mkdir()
    f = tmp_path / ".hydra" / "overrides.yaml"
    f.write_text("- env=hopper\n- context.sigma=0.1\n")
    assert read_overrides(tmp_path, meta) == ["env=hopper", "context.sigma=0.1"]  # the file first
    f.write_text("!!python/object/apply:os.system ['touch pwned']\n")
    assert read_overrides(tmp_path) is None and not (tmp_path / "pwned").exists()
    assert read_overrides(tmp_path / "nowhere") is None


def _rows(*specs) -> pd.DataFrame:
    cols = ["path", "env", "method", "seed", "protocol", "departures"]
    base = {"tasks_seed": 0, "head_init": "nearest_head", "alpha": 0.5, "partial": False}
    return pd.DataFrame([{**dict(zip(cols, s, strict=True)), **base} for s in specs])


def test_the_main_runs_leave_out_variants_and_runs_sharing_a_seed():
    defaults = {"navigation_type1": {"context": {"alpha": 0.5}, "tasks": {"seed": 0}}}
    runs = _rows(
        ("a", "navigation_type1", "naive", 0, "paper", ""),
        ("b", "navigation_type1", "naive", 1, "paper", ""),
        ("c", "navigation_type1", "naive", 1, "paper", "algo.lr=0.1"),  # a variant
        ("d", "navigation_type1", "oracle", 0, "paper", ""),
        ("e", "navigation_type1", "oracle", 0, "paper", ""),  # the same seed again
    )
    ctx = Context(runs=runs, defaults=defaults, intervals={})
    main, protocol = ctx.main_runs(["navigation_type1"])
    assert protocol == "paper" and sorted(main["path"]) == ["a", "b"]
    assert list(ctx.variants()["path"]) == ["c"]
    assert ctx.conflicts == {"env=navigation_type1 method=oracle protocol=paper seed=0": ["d", "e"]}


def _dacorl_cell(out: Path) -> dict:
    with open(out / "table1.csv") as f:
        rows = [r for r in csv.DictReader(f) if r["row"] == "dacorl"]
    return next(r for r in rows if r["column"] == "navigation_type1")


def test_a_variant_run_is_reported_and_kept_out_of_table1(tmp_path, warm_cache):
    runs = tmp_path / "runs"
    shutil.copytree(DACORL_T1, runs / "table1/dacorl")
    (variant,) = smoke_dirs(
        runs,
        {
            "variant": [
                "env=navigation_type1",
                "method=dacorl",
                "seed=0",
                "context.sigma=0.1",
                "tracking.rerun=false",
            ]
        },
    ).values()
    cache = warm_cache(tmp_path / "cache")
    out = tmp_path / "tables"
    args = ["tables", "--runs", str(runs), "--out", str(out), "--cache", str(cache)]

    assert analysis_main(args) == 0
    cell = _dacorl_cell(out)
    assert cell["seeds"] == "0;1;2", cell  # the fixture's three runs, not the variant
    missing = (out / "missing.txt").read_text()
    assert "variant: context.sigma=0.1" in missing
    listed = pd.read_csv(out / "runs.csv", keep_default_na=False)
    assert dict(zip(listed["path"], listed["departures"], strict=True))["variant"] == (
        "context.sigma=0.1"
    )

    # the MCAP keeps a copy: without .hydra/ the run is still known for a variant
    shutil.rmtree(variant / ".hydra")
    assert analysis_main(args) == 0
    assert _dacorl_cell(out)["seeds"] == "0;1;2"
    assert "variant: context.sigma=0.1" in (out / "missing.txt").read_text()


def test_a_cell_missing_for_its_settings_says_its_runs_were_left_out():
    from analysis.tables_methods import _left_out_notes

    runs = _rows(("v", "navigation_type1", "dacorl", 0, "paper", "context.sigma=0.1"))
    ctx = Context(runs=runs, defaults={}, intervals={})
    cells = {("dacorl", "navigation_type1"): None, ("naive", "navigation_type1"): None}
    (note,) = _left_out_notes(ctx, cells, "paper")
    assert note.startswith("*missing* DaCoRL on Type I (1):") and "left out" in note
    assert _left_out_notes(ctx, cells, "quick") == []  # no run at that protocol: absent
