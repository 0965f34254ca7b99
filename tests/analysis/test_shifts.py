"""Where CRL-Unsup's detector fires (analysis/shifts.py)."""

from __future__ import annotations

from pathlib import Path

from analysis.__main__ import main as analysis_main
from analysis.shifts import classify, shifts_table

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
