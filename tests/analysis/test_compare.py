"""python -m analysis compare: runs side by side in one recording, read back from the file."""

from __future__ import annotations

import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from analysis.compare import main
from dacorl.tracking import read_run
from dacorl.tracking.rerun_blueprint import read_blueprint

REPO = Path(__file__).resolve().parents[2]
METHODS, SEEDS = ("dacorl", "naive"), (0, 1, 2)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory) -> Path:
    """A finished sweep of two methods x three seeds (smoke protocol, MCAP only)."""
    out = tmp_path_factory.mktemp("sweep")
    subprocess.run(
        [
            sys.executable,
            str(REPO / "launch" / "train.py"),
            "-m",
            "protocol=smoke",
            f"method={','.join(METHODS)}",
            f"seed={','.join(map(str, SEEDS))}",
            "tracking.rerun=false",
            "progress=false",
            f"hydra.sweep.dir={out}",
        ],
        cwd=REPO,
        check=True,
        capture_output=True,
        timeout=600,
    )
    return out


def _series(path: Path) -> dict[str, tuple[list[int], list[float]]]:
    """entity -> (iterations, values) of every scalar entity of the recording."""
    from rerun.chunk import RrdReader

    out: dict[str, tuple[list[int], list[float]]] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for c in RrdReader(path).stream():
            rb = c.to_record_batch()
            if "Scalars:scalars" not in rb.schema.names:
                continue
            its, vals = out.setdefault(c.entity_path, ([], []))
            its += rb.column("iteration").to_pylist()
            vals += [v[0] for v in rb.column("Scalars:scalars").to_pylist()]
    return out


def _text(path: Path, entity: str) -> str:
    from rerun.chunk import RrdReader

    for c in RrdReader(path).stream():
        if c.entity_path == entity:
            return c.to_record_batch().column("TextDocument:text").to_pylist()[-1][0]
    raise KeyError(entity)


def test_compare_sweep_entities_values_and_layout(sweep, tmp_path, capsys):
    out = tmp_path / "compare.rrd"
    assert main([str(sweep), "-o", str(out)]) == 0
    assert "6 runs (6 finished) of 2 method(s)" in capsys.readouterr().out
    series = _series(out)
    # an entity per method and seed, for every metric
    for m in METHODS:
        for s in SEEDS:
            for metric in ("R_ave", "R_bar_ave", "forgetting", "K"):
                assert f"/runs/{m}/seed{s}/{metric}" in series, (m, s, metric)
    # the mean over seeds at each test, inside its band
    runs = {}
    for d in sorted(sweep.glob("*_seed*")):
        topics, meta = read_run(d)
        name = d.name.split("_")[-2]
        runs.setdefault(name, []).append([t["R_ave"] for t in topics["/test"]])
    for m in METHODS:
        its, mean = series[f"/mean/R_ave/{m}"]
        want = np.mean(np.array(runs[m]), axis=0)
        np.testing.assert_allclose(mean, want)
        _, lo = series[f"/band/R_ave/{m}/lo"]
        _, hi = series[f"/band/R_ave/{m}/hi"]
        assert (np.array(lo) <= np.array(mean) + 1e-9).all()
        assert (np.array(mean) <= np.array(hi) + 1e-9).all()
        assert series[f"/mean/K/{m}"][1][-1] >= 1
    # the table of final metrics
    table = _text(out, "/table")
    assert "| dacorl | 3 (3) |" in table and "| naive | 3 (3) |" in table
    # the comparison layout
    bp = read_blueprint(out)
    views = {v["name"]: v for v in bp["views"].values()}
    for metric, title in (
        ("R_ave", "R_ave (test return)"),
        ("R_bar_ave", "R-bar_ave so far"),
        ("forgetting", "Forgetting so far"),
        ("K", "K_t (contexts so far)"),
    ):
        v = views[f"{title}: mean and 95% CI per method"]
        assert v["contents"] == [f"/mean/{metric}/**", f"/band/{metric}/**"]
        assert v.get("TimeAxis:view_range") == {"start": None, "end": None}
        seeds = views[f"{title} per seed"]["contents"]
        assert sorted(seeds) == sorted(
            f"/runs/{m}/seed{s}/{metric}" for m in METHODS for s in SEEDS
        )
    assert views["Final metrics"]["origin"] == "/table"
    assert bp["panels"]["time_panel"]["TimePanelBlueprint:play_state"] == 3
    assert bp["order"][0] == "R_ave (test return): mean and 95% CI per method"


def test_compare_sweep_still_running(sweep, tmp_path):
    """A run killed (or still going) after some tests: its finished tests only, marked."""
    live = tmp_path / "live"
    shutil.copytree(sweep, live)
    run = next(live.glob("*_naive_seed2"))
    (run / "summary.json").unlink()
    data = (run / "metrics.mcap").read_bytes()
    (run / "metrics.mcap").write_bytes(data[: len(data) // 2])
    out = tmp_path / "c.rrd"
    assert main([str(live), "-o", str(out)]) == 0
    series = _series(out)
    n_full = len(series["/runs/naive/seed0/R_ave"][0])
    n_cut = len(series["/runs/naive/seed2/R_ave"][0])
    assert 0 < n_cut < n_full
    # past the cut, the mean is over the two seeds that have those tests
    its, mean = series["/mean/R_ave/naive"]
    assert len(its) == n_full
    s0, s1 = (series[f"/runs/naive/seed{s}/R_ave"][1] for s in (0, 1))
    assert mean[-1] == pytest.approx((s0[-1] + s1[-1]) / 2)
    table = _text(out, "/table")
    assert "| naive | 3 (2) |" in table and "| 2 † |" in table


def test_compare_labels_runs_that_differ_beyond_the_method(sweep, tmp_path, capsys):
    """Two groups of one method that differ in another key get it in their labels."""
    from analysis.compare import label_runs, load_run

    runs = [load_run(d) for d in sorted(sweep.glob("*_dacorl_seed*"))]
    runs[0].config["head_init"]["name"] = "random"
    label_runs(runs)
    assert runs[0].label == "dacorl (head_init=random)"
    assert {r.label for r in runs[1:]} == {"dacorl (head_init=nearest_head)"}
    assert main([str(tmp_path / "nothing")]) == 2
