"""The campaign's per-run status table (analysis/campaign.py)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from analysis.__main__ import main as analysis_main
from analysis.campaign import campaign_runs, run_minutes


def _run(
    root: Path, env: str, method: str, seed: int, protocol: str, gaps_s=None, head_init=None
) -> None:
    d = root / env / (head_init or method) / f"seed{seed}"  # as the Fig. 7 sweep lays them out
    d.mkdir(parents=True)
    s = dict(env=env, method=method, seed=seed, protocol=protocol, R_bar_ave=-10.0 - seed)
    if head_init is not None:
        s["head_init"] = head_init
    if head_init not in (None, "nearest_head"):  # Fig. 7's other head inits
        s["R_bar_ave"] = -40.0 - seed
    s.update(forgetting=1.5, num_contexts=4, ari=0.9)
    (d / "summary.json").write_text(json.dumps(s))
    if gaps_s is not None:
        t, lines = 0, []
        for p, g in enumerate([0, *gaps_s], start=1):
            t += g
            lines.append(
                f"[2026-12-16 10:{t // 60:02d}:{t % 60:02d},123][dacorl][INFO] - period "
                f"{p}/{len(gaps_s) + 1}: context 0 (true 0), K=1, R_ave -20.0"
            )
        (d / "train.log").write_text("\n".join(["some other line", *lines]) + "\n")


def test_minutes_are_the_median_period_times_the_periods(tmp_path):
    # 5 periods, gaps 10, 20, 600 (a pause), 30 s: median 25 s x 5 periods, not the 660 s span
    _run(tmp_path, "navigation_type1", "naive", 0, "paper", gaps_s=[10, 20, 600, 30])
    log = tmp_path / "navigation_type1" / "naive" / "seed0" / "train.log"
    assert run_minutes(log) == pytest.approx(25 * 5 / 60)
    assert run_minutes(tmp_path / "missing.log") is None


def test_the_table_keeps_one_protocol_and_the_fixed_order(tmp_path, capsys):
    _run(tmp_path, "navigation_type2", "dacorl", 1, "paper", gaps_s=[60])
    _run(tmp_path, "navigation_type2", "dacorl", 0, "paper")
    _run(tmp_path, "navigation_type1", "oracle", 0, "paper")
    _run(tmp_path, "navigation_type1", "naive", 0, "paper")
    _run(tmp_path, "navigation_type1", "naive", 1, "quick")  # another protocol: left out
    assert len(campaign_runs(tmp_path)) == 4
    assert analysis_main(["campaign", str(tmp_path)]) == 0
    rows = [r for r in capsys.readouterr().out.splitlines() if r.startswith("| navigation")]
    assert [r.split(" | ")[:3] for r in rows] == [
        ["| navigation_type1", "Naive", "0"],
        ["| navigation_type1", "DaCoRL (Oracle)", "0"],
        ["| navigation_type2", "DaCoRL", "0,1"],
    ]
    assert rows[2].split(" | ")[3] == "-10.00, -11.00" and rows[2].endswith("| –, 2 |")


def _train_record(run: Path, returns_by_period: list[list[float]]) -> None:
    from dacorl.tracking.mcap_sink import McapSink

    sink = McapSink(run / "metrics.mcap")
    g = 0
    for period, returns in enumerate(returns_by_period):
        for i, r in enumerate(returns):
            rec = dict(global_iteration=g, period=period, iteration=i, train_return=r)
            sink.log("/train", rec, g)
            g += 1
    sink.close()


def test_flat_periods_are_stuck_at_a_low_value_not_merely_low(tmp_path, capsys):
    from analysis.campaign import flat_periods

    run = tmp_path / "navigation_type2" / "oracle" / "seed0"
    _run(tmp_path, "navigation_type2", "oracle", 0, "paper")
    rng = np.random.default_rng(0)
    _train_record(
        run,
        [
            list(-99.4 + 0.01 * rng.standard_normal(150)),  # stuck: low and flat
            list(-95 + 10 * rng.standard_normal(150)),  # low, still exploring
            [-6.4] * 150,  # flat, at the optimum
            [-50.0] * 50 + [-99.4] * 100,  # stuck over its last 100 iterations
        ],
    )
    summary = json.loads((run / "summary.json").read_text())
    (run / "summary.json").write_text(json.dumps({**summary, "true_contexts": [1, 2, 1, 3]}))
    assert flat_periods(run) == [0, 3]
    assert analysis_main(["campaign", str(tmp_path), "--flat"]) == 0
    assert "| navigation_type2/oracle/seed0 | 0, 3 | 1, 3 |" in capsys.readouterr().out


def test_unfinished_runs_show_how_far_they_got_and_the_time_left(tmp_path, capsys):
    """A started run without summary.json: its last finished period (a resumed run logs one
    twice) and the median period so far times the periods left; other protocols left out."""
    from analysis.campaign import unfinished_runs

    _run(tmp_path, "halfcheetah", "naive", 0, "paper", gaps_s=[200, 180, 1500, 190, 190])
    _run(tmp_path, "halfcheetah", "llirl", 0, "quick", gaps_s=[10])
    for method, protocol in (("naive", "paper"), ("llirl", "quick")):
        d = tmp_path / "halfcheetah" / method / "seed0"
        (d / "summary.json").unlink()
        cfg = {"protocol": {"name": protocol}, "tasks": {"num_tasks": 50}}
        (d / "run_identity.json").write_text(json.dumps({"config": cfg, "git": {}}))
    log = tmp_path / "halfcheetah" / "naive" / "seed0" / "train.log"
    lines = log.read_text().splitlines()
    log.write_text("\n".join([*lines, lines[-1]]) + "\n")  # period 6 logged again on resume
    log.write_text(log.read_text().replace("/6:", "/50:"))
    (row,) = unfinished_runs(tmp_path)
    assert (row.path, row.periods_done, row.periods) == ("halfcheetah/naive/seed0", 6, 50)
    assert row.median_period_s == 190 and row.hours_left == pytest.approx(190 * 44 / 3600)
    assert analysis_main(["campaign", str(tmp_path)]) == 0
    assert "| halfcheetah/naive/seed0 | 6/50 | 190 | 2.3 |" in capsys.readouterr().out


def test_merge_adds_the_missing_seeds_in_order_and_refuses_a_disagreeing_table(tmp_path, capsys):
    from analysis.campaign import HEADER

    doc = tmp_path / "campaign.md"
    doc.write_text(
        "## Status\n\n"
        f"{HEADER}\n|---|---|---|---|---|---|---|---|\n"
        "| navigation_type1 | Naive | 0,2 | -10.00, -12.00 | 1.50, 1.50 | 4, 4 | 0.90, 0.90 "
        "| 20, 21 |\n"
        "| navigation_type3 | LLIRL | 0 | -30.00 | 2.00 | 5 | 0.50 | 30 |\n"
        "\nprose after the table\n"
    )
    runs = tmp_path / "out"
    _run(runs, "navigation_type1", "naive", 1, "paper", gaps_s=[60])  # between the seeds held
    _run(runs, "navigation_type1", "naive", 2, "paper")  # held already, and it agrees
    _run(runs, "navigation_type2", "oracle", 0, "paper")  # a row the table lacks
    assert analysis_main(["campaign", str(runs), "--merge", str(doc)]) == 0
    assert "2 run(s) added" in capsys.readouterr().out
    lines = doc.read_text().splitlines()
    assert lines[4:7] == [
        "| navigation_type1 | Naive | 0,1,2 | -10.00, -11.00, -12.00 | 1.50, 1.50, 1.50 | 4, 4, 4 "
        "| 0.90, 0.90, 0.90 | 20, 2, 21 |",
        "| navigation_type2 | DaCoRL (Oracle) | 0 | -10.00 | 1.50 | 4 | 0.90 | – |",
        "| navigation_type3 | LLIRL | 0 | -30.00 | 2.00 | 5 | 0.50 | 30 |",
    ]
    assert lines[-1] == "prose after the table"
    # a run whose values differ from the table's for its seed: one line, nothing written
    before = doc.read_text()
    _run(runs, "navigation_type3", "llirl", 0, "paper")  # R_bar_ave -10.00, the table -30.00
    with pytest.raises(SystemExit):
        analysis_main(["campaign", str(runs), "--merge", str(doc)])
    assert "navigation_type3 llirl seed 0: the table has -30.00" in capsys.readouterr().err
    assert doc.read_text() == before


def test_a_run_at_another_head_init_is_a_row_of_its_own(tmp_path, capsys):
    """Fig. 7's runs are DaCoRL's at the same seeds as Table I's: the merge must neither
    refuse them as disagreeing with DaCoRL's row nor add them to it."""
    from analysis.campaign import HEADER

    doc = tmp_path / "campaign.md"
    doc.write_text(
        f"{HEADER}\n|---|---|---|---|---|---|---|---|\n"
        "| navigation_type1 | DaCoRL | 0 | -10.00 | 1.50 | 4 | 0.90 | 20 |\n"
    )
    runs = tmp_path / "out"
    _run(runs, "navigation_type1", "dacorl", 0, "paper", head_init="random_head")
    _run(runs, "navigation_type1", "dacorl", 0, "paper", head_init="random")
    _run(runs, "navigation_type1", "dacorl", 0, "paper", head_init="nearest_head")  # Table I's
    assert analysis_main(["campaign", str(runs), "--merge", str(doc)]) == 0
    out = capsys.readouterr().out
    assert "2 run(s) added" in out and "dacorl@random seed0" in out
    rows = doc.read_text().splitlines()[2:]
    assert rows == [
        "| navigation_type1 | DaCoRL | 0 | -10.00 | 1.50 | 4 | 0.90 | 20 |",
        "| navigation_type1 | DaCoRL, head init random | 0 | -40.00 | 1.50 | 4 | 0.90 | – |",
        "| navigation_type1 | DaCoRL, head init random_head | 0 | -40.00 | 1.50 | 4 | 0.90 | – |",
    ]
    # the rows it wrote read back as the same runs: a second merge adds nothing, refuses nothing
    assert analysis_main(["campaign", str(runs), "--merge", str(doc)]) == 0
    assert "0 run(s) added" in capsys.readouterr().out
    assert doc.read_text().splitlines()[2:] == rows
