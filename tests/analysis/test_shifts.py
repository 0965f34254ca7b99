"""Where CRL-Unsup's detector fires (analysis/shifts.py)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from support import smoke_dirs

from analysis.__main__ import main as analysis_main
from analysis.shifts import classify, replay, shifts_table, train_returns

REPO = Path(__file__).resolve().parents[2]


def _summary(batches, labels, iterations):
    return {
        "env": "navigation_type1",
        "protocol": "quick",
        "seed": 0,
        "tasks_seed": 0,
        "R_bar_ave": -20.0,
        "iterations": iterations,
        "true_contexts": labels,
        "consolidated_batches": batches,
    }


def test_an_onset_is_classified_by_the_period_it_opens():
    # 5 tasks of 100 updates; batch b (counted from 1) has its onset at global iteration b
    s = _summary([100, 200, 250, 400, 99], [0, 0, 1, 1, 0], 500)
    r = classify("run", s)
    assert (r.within, r.between, r.mid_period) == (1, 2, 2)  # 100: 0->0; 200, 400: switches
    assert r.real_between == 2 and r.consolidations == 5


def test_other_methods_have_no_shift_record():
    s = _summary([1], [0, 1], 2)
    del s["consolidated_batches"]
    assert classify("run", s) is None


def test_the_published_quick_check_counts_are_those_of_docs_crlunsup(capsys):
    # docs/crlunsup.md's check table (tasks.seed 0), made by an earlier script from the runs
    rows = shifts_table(REPO / "analysis" / "results_faithful_quick")
    got = {r.env: (r.consolidations, r.between, r.within, r.mid_period) for r in rows}
    assert got["navigation_type1"] == (23, 22, 1, 0)
    assert got["navigation_type2"] == (21, 13, 0, 8)
    assert got["navigation_type3"] == (27, 18, 7, 2)
    assert analysis_main(["shifts", str(REPO / "analysis" / "results_faithful_quick")]) == 0
    assert "| navigation_type1 | quick | 0 | 0 | 23 | 22 | 1 | 0 | 35 |" in capsys.readouterr().out


@pytest.fixture(scope="module")
def crl_run(tmp_path_factory) -> Path:
    """A smoke CRL-Unsup run whose threshold 0 fires whenever the short window dips below the
    long one: several detections, each with its onset found in the window."""
    args = ["tracking.rerun=false", "method=crlunsup_ewc", "method.long_window=4"]
    args += ["method.short_window=2", "method.cooldown=2", "method.threshold=0"]
    return smoke_dirs(tmp_path_factory.mktemp("shifts"), {"crl": args})["crl"]


def test_a_replay_at_the_runs_own_threshold_gives_back_its_consolidations(crl_run, capsys):
    s = json.loads((crl_run / "summary.json").read_text())
    assert len(s["consolidated_batches"]) >= 2
    got = replay(train_returns(crl_run), 0.0, long_window=4, short_window=2, cooldown=2)
    assert got == s["consolidated_batches"]
    assert replay(train_returns(crl_run), -1e9, 4, 2, 2) == []  # a bar no dip reaches
    assert analysis_main(["shifts", str(crl_run.parent), "--replay", "0"]) == 0
    out = capsys.readouterr().out
    assert f"| crl | {len(got)} |" in out
