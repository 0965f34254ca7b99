"""Compact results (analysis/results.py): export, read back, and the published tables."""

from __future__ import annotations

import filecmp
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from analysis.__main__ import main as analysis_main
from analysis.load import load_runs
from analysis.results import PUBLISHED, export, is_results_dir, load_results, load_summaries

REPO = Path(__file__).resolve().parents[2]
RUNS = REPO / "tests" / "fixtures" / "runs"


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory, warm_cache) -> Path:
    return warm_cache(tmp_path_factory.mktemp("results-cache"))


@pytest.fixture(scope="module")
def exported(tmp_path_factory, cache_dir) -> Path:
    out = tmp_path_factory.mktemp("results")
    export(
        load_runs(RUNS, cache_dir=cache_dir), out, include_partial=True, commits_on_main=False
    )  # the fixtures ran from working trees
    return out


def _files(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir() if p.is_file())


def _tree(d: Path) -> list[str]:
    """Every file under ``d``, relative: a results directory's shards included."""
    return sorted(str(p.relative_to(d)) for p in d.rglob("*") if p.is_file())


def test_tables_from_results_equal_tables_from_runs_byte_for_byte(exported, cache_dir, tmp_path):
    live, stored = tmp_path / "live", tmp_path / "stored"
    for runs, out in ((RUNS, live), (exported, stored)):
        assert (
            analysis_main(
                ["tables", "--runs", str(runs), "--out", str(out), "--cache", str(cache_dir)]
            )
            == 0
        )
    assert _files(live) == _files(stored) and "table1.md" in _files(live)
    _, mismatch, errors = filecmp.cmpfiles(live, stored, _files(live), shallow=False)
    assert not mismatch and not errors


def test_results_read_back_what_the_runs_hold(exported, cache_dir):
    rs, back = load_runs(RUNS, cache_dir=cache_dir), load_results(exported)
    assert is_results_dir(exported) and not is_results_dir(RUNS)
    assert back.runs["path"].tolist() == sorted(rs.runs["path"])
    a, b = rs.curves().sort_values(["path", "global_iteration"]), back.curves()
    assert a["R_ave"].tolist() == b.sort_values(["path", "global_iteration"])["R_ave"].tolist()
    # training returns: the mean over periods per within-task iteration, what Fig. 7 draws
    ta = rs.train().groupby(["path", "iteration"], as_index=False)["train_return"].mean()
    tb = back.train().sort_values(["path", "iteration"])
    assert ta["path"].tolist() == tb["path"].tolist()
    assert ta["train_return"].tolist() == tb["train_return"].tolist()
    summaries = load_summaries(exported)
    finished = [r for r in rs.records if r.summary is not None]
    assert len(summaries) == len(finished)
    for r in finished:  # every key but the R_ave curve, floats to 6 significant digits
        s = summaries[r.path]
        assert set(s) == set(r.summary) - {"R_ave", "eval_iterations"}
        assert s["context_assignments"] == r.summary["context_assignments"]
        assert np.allclose(s["transfer_matrix"], r.summary["transfer_matrix"], rtol=1e-5)
        assert s["R_bar_ave"] == pytest.approx(r.summary["R_bar_ave"], rel=1e-5)


def test_export_leaves_partial_runs_out_and_is_deterministic(cache_dir, tmp_path):
    rs = load_runs(RUNS, cache_dir=cache_dir)
    n_partial = int(rs.runs["partial"].sum())
    assert n_partial >= 1  # the fixtures hold one run cut short
    one, two = tmp_path / "a", tmp_path / "b"
    export(rs, one, commits_on_main=False)
    export(rs, two, commits_on_main=False)
    manifest = json.loads((one / "results.json").read_text())
    assert manifest["runs"] == len(rs.runs) - n_partial
    assert manifest["left_out_partial"] == n_partial
    assert not load_results(one).runs["partial"].any()
    assert _tree(one) == _tree(two) and any(f.startswith("runs/") for f in _tree(one))
    _, mismatch, errors = filecmp.cmpfiles(one, two, _tree(one), shallow=False)
    assert not mismatch and not errors  # gzip without timestamps: same runs, same bytes


def test_exporting_the_same_runs_again_changes_no_byte(cache_dir, tmp_path):
    # the runs an export holds again replace their old rows whole: none is kept twice, and
    # the training curve is not averaged with its own stored copy
    rs = load_runs(RUNS, cache_dir=cache_dir)
    once, twice = tmp_path / "once", tmp_path / "twice"
    export(rs, once, commits_on_main=False)
    export(rs, twice, commits_on_main=False)
    ex = export(rs, twice, commits_on_main=False)
    assert ex.kept == 0 and ex.added == json.loads((once / "results.json").read_text())["runs"]
    assert _tree(once) == _tree(twice)
    _, mismatch, errors = filecmp.cmpfiles(once, twice, _tree(once), shallow=False)
    assert not mismatch and not errors
    back = load_results(twice)
    assert not back.curves().duplicated(["path", "global_iteration"]).any()
    assert not back.test_returns().duplicated(["path", "test"]).any()


def test_a_published_run_with_other_results_is_kept_unless_replaced(cache_dir, tmp_path):
    rs = load_runs(RUNS, cache_dir=cache_dir)
    export(rs, tmp_path, commits_on_main=False)
    before = {f: (tmp_path / f).read_bytes() for f in _tree(tmp_path) if f != "results.json"}
    path = rs.runs.loc[~rs.runs["partial"], "path"].iloc[0]
    old = float(rs.runs.loc[rs.runs["path"] == path, "R_bar_ave"].iloc[0])
    rs.runs.loc[rs.runs["path"] == path, "R_bar_ave"] = old + 1.0  # "re-run", other result
    ex = export(rs, tmp_path, commits_on_main=False)
    assert [p for p, _ in ex.refused] == [path]
    assert "already published" in ex.refused[0][1] and "--replace" in ex.refused[0][1]
    after = {f: (tmp_path / f).read_bytes() for f in _tree(tmp_path) if f != "results.json"}
    assert after == before  # the published copy stays, byte for byte, none of it doubled
    ex = export(rs, tmp_path, commits_on_main=False, replace=True)
    assert not ex.refused
    back = load_results(tmp_path).runs.set_index("path")["R_bar_ave"]
    assert back[path] == old + 1.0
    assert not load_results(tmp_path).curves().duplicated(["path", "global_iteration"]).any()


def test_a_results_directory_has_one_shard_per_table_cell(exported):
    back = load_results(exported)
    cells = back.runs.groupby(["protocol", "env", "method"])["path"].apply(set)
    shards = sorted((exported / "runs").glob("*/*/*"))
    assert len(shards) == len(cells)
    for (protocol, env, method), paths in cells.items():
        d = exported / "runs" / protocol / env / method
        assert set(pd.read_csv(d / "curves.csv.gz")["path"]) <= paths
        assert set(pd.read_csv(d / "train.csv.gz")["path"]) == paths


def test_figures_build_from_results(exported, cache_dir, tmp_path):
    assert (
        analysis_main(
            ["figures", "--runs", str(exported), "--out", str(tmp_path), "--cache", str(cache_dir)]
        )
        == 0
    )
    assert {f"fig{k}.png" for k in (3, 4, 7, 9)} <= set(_files(tmp_path))


def test_a_fresh_clone_regenerates_the_published_tables(cache_dir, tmp_path, monkeypatch, capsys):
    """`make tables` where outputs/ holds no runs reads analysis/results and writes exactly
    the committed analysis/results/tables."""
    assert is_results_dir(PUBLISHED), "analysis/results is not a results directory"
    published = PUBLISHED / "tables"
    monkeypatch.chdir(tmp_path)  # no outputs/ here, as on a fresh clone
    out = tmp_path / "outputs" / "paper" / "tables"
    assert analysis_main(["tables", "--out", str(out), "--cache", str(cache_dir)]) == 0
    assert "using the committed results" in capsys.readouterr().out
    names = _files(published)
    assert _files(out) == names and "table1.md" in names
    _, mismatch, errors = filecmp.cmpfiles(out, published, names, shallow=False)
    assert not mismatch and not errors, mismatch


def test_a_fresh_clone_regenerates_the_published_figures(cache_dir, tmp_path, monkeypatch):
    """`make figures` where outputs/ holds no runs writes exactly the committed
    analysis/results/figures: every png, pdf and the captions, byte for byte."""
    published = PUBLISHED / "figures"
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "outputs" / "paper" / "figures"
    assert analysis_main(["figures", "--out", str(out), "--cache", str(cache_dir)]) == 0
    names = _files(published)
    assert _files(out) == names and {"fig3.png", "fig3.pdf", "captions.md"} <= set(names)
    _, mismatch, errors = filecmp.cmpfiles(out, published, names, shallow=False)
    assert not mismatch and not errors, mismatch


def test_the_report_quotes_a_table_beside_the_paper(tmp_path):
    from analysis.report import render

    (tmp_path / "tables").mkdir()
    (tmp_path / "tables" / "table1.md").write_text(
        "# Table I: x\n\nOurs: mean; protocol `quick`.\n\n| a |\n|:-:|\n| 1 |\n\n"
        "Beside the paper:\n\n| a (ours) | a (paper) |\n|:-:|:-:|\n| 1 | 2 |\n\n- a note\n"
    )
    text = "intro\n<!-- include tables/table1.md -->\nstale\n<!-- /include -->\nend\n"
    out = render(text, tmp_path)
    assert out == (
        "intro\n<!-- include tables/table1.md -->\nOurs: mean; protocol `quick`.\n\n"
        "| a (ours) | a (paper) |\n|:-:|:-:|\n| 1 | 2 |\n\n- a note\n"
        "<!-- /include -->\nend\n"
    )
    assert render(out, tmp_path) == out
    assert "not been published" in render(text.replace("table1", "table9"), tmp_path)


def test_the_committed_report_quotes_the_published_tables():
    from analysis.report import REPORT, main

    assert REPORT.is_file()
    assert main(check=True) == 0


def test_a_run_that_has_just_started_is_skipped_not_fatal(tmp_path, capsys):
    """Exporting while a sweep runs: a run directory whose MCAP holds no config yet is
    listed and skipped; the finished runs beside it are exported."""
    import shutil

    done = "table1_navigation/smoke/navigation_type1/dacorl/seed0"
    shutil.copytree(RUNS / done, tmp_path / "runs" / done)
    young = tmp_path / "runs" / "table1_navigation/smoke/navigation_type1/naive/seed0"
    young.mkdir(parents=True)
    (young / "metrics.mcap").write_bytes(b"")  # opened by the writer, nothing flushed yet
    rs = load_runs(tmp_path / "runs")
    assert rs.unreadable == ["table1_navigation/smoke/navigation_type1/naive/seed0"]
    assert list(rs.runs["path"]) == [done]
    assert (
        analysis_main(
            [
                "export",
                "--runs",
                str(tmp_path / "runs"),
                "--out",
                str(tmp_path / "results"),
                "--no-cache",
            ]
        )
        == 0
    )
    out = capsys.readouterr()
    assert "1 run(s) just started" in out.out
    # the finished run is considered, and refused: the fixtures ran from a working tree
    assert f"refused: {tmp_path / 'runs' / done}: ran from a dirty tree" in out.err


def _finished_set(cache_dir):
    rs = load_runs(RUNS, cache_dir=cache_dir)
    return rs, [r for r in rs.records if r.summary is not None]


def test_export_refuses_runs_from_a_dirty_tree_or_off_main(cache_dir, tmp_path):
    import copy

    rs, done = _finished_set(cache_dir)
    rs = copy.deepcopy(rs)
    done = [r for r in rs.records if r.summary is not None]
    assert len(done) >= 3
    clean, dirty, stray = done[0], done[1], done[2]
    clean.summary["git"] = {"commit": "a" * 40, "dirty": "false"}
    dirty.summary["git"] = {"commit": "a" * 40, "dirty": "true"}
    stray.summary["git"] = {"commit": "b" * 40, "dirty": "false"}
    for r in done[3:]:
        r.summary["git"] = {"commit": "a" * 40, "dirty": "false"}
    ex = export(rs, tmp_path, commits_on_main=lambda c: c == "a" * 40)
    reasons = dict(ex.refused)
    assert set(reasons) == {dirty.path, stray.path}
    assert "dirty" in reasons[dirty.path] and "not on main" in reasons[stray.path]
    published = set(load_results(tmp_path).runs["path"])
    assert clean.path in published and not published & set(reasons)
    assert set(load_results(tmp_path).runs["commit"]) == {"a" * 40}


def test_on_main_knows_main_and_rejects_an_unknown_commit():
    import subprocess

    from analysis.results import on_main

    head = subprocess.run(
        ["git", "rev-parse", "main"], cwd=REPO, capture_output=True, text=True
    ).stdout.strip()
    check = on_main(REPO)
    assert check(head) and not check("0" * 40)


def test_export_merges_into_published_results_and_keeps_per_test_returns(cache_dir, tmp_path):
    rs, done = _finished_set(cache_dir)
    first = [r.path for r in done[:2]]
    rest = load_runs(RUNS, cache_dir=cache_dir)
    # export two runs, then the others: the first two stay, nothing is duplicated
    part = load_runs(RUNS, cache_dir=cache_dir)
    part.records = [r for r in part.records if r.path in first]
    part.runs = part.runs[part.runs["path"].isin(first)]
    export(part, tmp_path, commits_on_main=False)
    rest.records = [r for r in rest.records if r.path not in first]
    rest.runs = rest.runs[~rest.runs["path"].isin(first)]
    ex = export(rest, tmp_path, commits_on_main=False)
    back = load_results(tmp_path)
    assert ex.kept == 2
    assert sorted(back.runs["path"]) == sorted(rs.runs.loc[~rs.runs["partial"], "path"])
    assert set(load_summaries(tmp_path)) == {r.path for r in done}
    tests = back.test_returns()
    for r in done:
        got = tests[tests["path"] == r.path].sort_values("test")["returns"]
        vals = np.array([[float(x) for x in row.split()] for row in got])
        assert vals.shape == r.test_returns.shape
        assert np.allclose(vals, r.test_returns, rtol=1e-5)


def test_the_published_paper_runs_are_clean_and_the_quick_tables_regenerate(
    cache_dir, tmp_path, monkeypatch
):
    """analysis/results holds every published run. Its paper-protocol runs (the campaign of
    issue 14) all come from clean trees, and `make tables ARGS="--protocol quick"` writes
    exactly the committed tables_quick/ (tables/ is the fresh-clone test's)."""
    runs = load_results(PUBLISHED).runs
    paper = runs[runs["protocol"] == "paper"]
    assert len(paper) and set(paper["dirty"]) == {"false"}
    assert set(paper["tasks_seed"]) == {0}  # the tables' sequence, never the selection one
    monkeypatch.chdir(tmp_path)  # no outputs/ here, as on a fresh clone
    out = tmp_path / "quick"
    args = ["tables", "--protocol", "quick", "--out", str(out), "--cache", str(cache_dir)]
    assert analysis_main(args) == 0
    stored = PUBLISHED / "tables_quick"
    names = _files(stored)
    assert _files(out) == names and "table1.md" in names
    _, mismatch, errors = filecmp.cmpfiles(out, stored, names, shallow=False)
    assert not mismatch and not errors, mismatch
    # and the main tables are the paper protocol's wherever a group has paper runs
    assert "protocol `paper`" in (PUBLISHED / "tables" / "table1.md").read_text()
    assert "protocol `quick`" in (stored / "table1.md").read_text()


def test_a_record_cut_after_its_summary_is_a_finished_run(tmp_path):
    """A kill after the summary was flushed but before the MCAP writer closed loses only the
    footer: the run is finished, not flagged partial; cut before the summary, it is partial."""
    import yaml

    from dacorl.tracking.mcap_sink import McapSink

    # a summary as dacorl/summary.py writes it (the analysis checks it against that schema)
    summary = json.loads(
        (RUNS / "table1_navigation/smoke/navigation_type1/naive/seed0/summary.json").read_text()
    )
    summary.update(R_bar_ave=-5.0, git={"commit": "x", "dirty": "false"})

    def write(run, with_summary: bool):
        run.mkdir(parents=True)
        sink = McapSink(run / "metrics.mcap")
        cfg = {
            "env": {"name": "navigation_type1"},
            "method": {"name": "naive"},
            "seed": int(with_summary),
            "protocol": {"name": "smoke", "iterations_per_task": 1},
        }
        sink.metadata("config", {"yaml": yaml.safe_dump(cfg)})
        sink.log(
            "/test",
            {"global_iteration": 1, "period": 0, "iteration": 1, "returns": [-5.0], "R_ave": -5.0},
            1,
        )
        if with_summary:
            sink.log("/summary", summary, 2)
        sink.flush()  # ... and the process is killed: no close(), no footer

    write(tmp_path / "runs" / "done", True)
    write(tmp_path / "runs" / "cut", False)
    rows = load_runs(tmp_path / "runs").runs.set_index("path")
    assert not rows.loc["done", "partial"] and rows.loc["done", "status"] == "complete"
    assert rows.loc["cut", "partial"]


def test_the_faithful_quick_tables_regenerate_byte_for_byte(cache_dir, tmp_path):
    """analysis/results_faithful_quick (issue 13's seed-0 re-run from commit 3095c57)."""
    stored = REPO / "analysis" / "results_faithful_quick"
    runs = load_results(stored).runs
    assert len(runs) == 18 and set(runs["dirty"]) == {"false"}
    assert set(runs["protocol"]) == {"quick"} and set(runs["seed"]) == {0}
    out = tmp_path / "tables"
    assert (
        analysis_main(
            ["tables", "--runs", str(stored), "--out", str(out), "--cache", str(cache_dir)]
        )
        == 0
    )
    names = _files(stored / "tables")
    _, mismatch, errors = filecmp.cmpfiles(out, stored / "tables", names, shallow=False)
    assert _files(out) == names and not mismatch and not errors, mismatch


#: what may carry a digit outside the quoted blocks: names, not results (figure, equation and
#: issue numbers, the ledger's statement ids, K_T groups)
_NAMES = (
    r"Figs?\. \d+",
    r"Eqs?\. \d+",
    r"issue \d+",
    r"\b[NMAC]\d+(-[NMAC]?\d+)?\b",
    r"\bc\d+\b",
    r"K_T \d+(-\d+)?",
    r"\b[Tt]est_\w+",
)


def test_every_number_of_the_report_is_a_quote():
    """Outside the quoted tables (checked byte for byte by report --check), REPORT.md states
    no number: no sentence can say what no table backs."""
    import re

    from analysis.report import _BLOCK, REPORT

    text = _BLOCK.sub("", REPORT.read_text())
    text = re.sub(r"```.*?```", "", text, flags=re.S)  # commands
    text = re.sub(r"`[^`]*`", "", text)  # paths, commands, config keys
    for pat in _NAMES:
        text = re.sub(pat, "", text)
    lines = [x for x in text.splitlines() if re.search(r"\d", x)]
    assert not lines, lines
    # it quotes the ledger, the aggregates and where the runs came from
    names = {m.group("name") for m in _BLOCK.finditer(REPORT.read_text())}
    assert {
        "tables/table1.md",
        "tables/table6.md",
        "tables/claims_summary.md",
        "tables/aggregate.md",
        "tables/provenance.md",
        "tables/table8.md",
        "figures/captions.md",
        "tables_quick/table1.md",
        "tables_quick/table3.md",
        "figures_quick/captions.md",
    } <= names
    # it leads with the paper-protocol Table I and forgetting table, then the ledger
    order = [m.group("name") for m in _BLOCK.finditer(REPORT.read_text())]
    assert order[:3] == ["tables/table1.md", "tables/table6.md", "tables/claims_summary.md"]
    for name in names:
        assert (PUBLISHED / name).is_file(), name


def test_the_published_ledger_gives_verdicts_only_from_paper_runs():
    import csv

    with open(PUBLISHED / "tables" / "claims.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) > 200
    decided = [r for r in rows if r["verdict"] in ("holds", "contradicted")]
    assert decided
    for r in decided:  # context detection alone (Table VII, no training), else paper runs:
        if r["family"] == "table7":
            continue
        assert r["protocol"] == "paper", r["id"]
        if r["family"] == "table8":  # Table VIII's episode counts are exact, not estimates
            continue
        assert int(r["n_a"]) >= 2, r["id"]
        if r["kind"] != "kvalue":  # K_T = the paper's K is one-sample: no b side
            assert int(r["n_b"]) >= 2, r["id"]
    assert {r["shape_protocol"] for r in rows} <= {"quick", ""}


def test_the_diagnostic_runs_are_clean_described_and_labelled_as_variants():
    """analysis/results_diagnostics: runs in no table, each from a clean tree and in its
    README; the baseline run is marked a variant, so no table would ever take it."""
    stored = REPO / "analysis" / "results_diagnostics"
    runs = load_results(stored).runs
    assert len(runs) >= 2 and set(runs["dirty"]) == {"false"} and not runs["partial"].any()
    readme = (stored / "README.md").read_text()
    assert all(f"`{p}`" in readme for p in runs["path"])
    departures = dict(zip(runs["path"], runs["departures"], strict=True))
    assert departures["oracle_baseline_linear_seed0"] == "algo.baseline=linear"
    assert departures["oracle_seed0"] == ""
