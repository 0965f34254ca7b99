"""A recording seen in a real browser: rerun's web viewer in headless Chromium loads it, and
its panels are not blank (tools/viewer_shot.py).

Not part of ``make test`` (marked ``scale``; it needs Debian's ``chromium`` and takes about a
minute): ``.venv/bin/python -m pytest -m scale tests/test_viewer_browser.py``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pytest

from bench.logging_cost import quick_run_records
from dacorl.tracking.rerun_sink import RerunSink

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "tools"))
from viewer_shot import find_chromium, shoot  # noqa: E402

pytestmark = [
    pytest.mark.scale,
    pytest.mark.skipif(find_chromium() is None, reason="no chromium on PATH"),
]


def _run_rrd(path: Path) -> Path:
    sink = RerunSink(
        path,
        name="browser check",
        iterations_per_task=20,
        logger=None,
        num_tasks=12,
        eval_every=5,
        nav_type=1,
        map_space="feature",
    )
    for topic, rec in quick_run_records(num_tasks=12, iterations_per_task=20, eval_every=5):
        if topic is None:
            sink.flush()
        else:
            sink.log(topic, rec, time.time_ns())
    sink.close()
    return path


def _check(report: dict, min_cells: int) -> None:
    assert report["loaded"], report  # every row of the file is in the viewer's recording
    assert report["viewer_rows"] == report["file_rows"] > 0
    assert report["bytes_served"] == report["rrd_bytes"]
    assert report["cells_with_data"] >= min_cells, report["cells"]


def test_run_recording_loads_and_draws(tmp_path):
    rrd = _run_rrd(tmp_path / "run.rrd")
    report = shoot(rrd, tmp_path / "run.png", width=1600, height=1000, timeout=180)
    _check(report, min_cells=10)  # of 12: plots, heatmaps, map, posterior
    assert (tmp_path / "run.png").stat().st_size > 50_000


def test_comparison_loads_and_draws(tmp_path):
    import numpy as np

    from analysis.compare import Run, build

    runs = []
    for m, method in enumerate(("dacorl", "naive")):
        for seed in range(3):
            rng = np.random.default_rng([m, seed])
            gi = np.arange(10, 210, 10)
            r_ave = -60 - 15 * m + np.cumsum(rng.normal(1 - m, 2, len(gi)))
            runs.append(
                Run(
                    path=Path(f"{method}/seed{seed}"),
                    config={"method": {"name": method}, "seed": seed},
                    method=method,
                    seed=seed,
                    finished=True,
                    gi=gi,
                    values={
                        "R_ave": r_ave,  # the methods apart: both colours show
                        "R_bar_ave": np.cumsum(r_ave) / np.arange(1, len(gi) + 1),
                        "forgetting": rng.normal(0, 1, len(gi)),
                        "K": np.minimum(1 + gi // (50 + 50 * m), 4) * 1.0,
                    },
                    summary={"R_bar_ave": float(r_ave.mean())},
                    extras={"ari": 1.0, "K": 4, "periods": 4, "tests": len(gi)},
                )
            )
    out = tmp_path / "compare.rrd"
    build(runs, out)
    report = shoot(out, tmp_path / "compare.png", width=1600, height=1000, timeout=180)
    _check(report, min_cells=8)  # of 12: four mean plots, the per-seed plot (red DaCoRL)
