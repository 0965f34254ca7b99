"""Runs side by side in one rerun recording, built from their MCAP records.

    python -m analysis compare RUN_OR_SWEEP_DIR [...] [-o compare.rrd] [--spawn]

rerun shows one recording at a time and cannot sync the timelines of several, so the runs are
copied into one: on the ``iteration`` timeline (global policy iteration),

- ``runs/<method>/seed<k>/{R_ave,R_bar_ave,forgetting,K}``: one entity per method and seed;
- ``mean/<metric>/<method>`` and ``band/<metric>/<method>/{lo,hi}``: the mean over the seeds
  at each test and its 95% interval (Student t, as the tables': ``analysis.stats``);
  ``K`` is K_t, the number of contexts at the test's period;
- ``table``: the final metrics per method and per run (a markdown document);
- ``behaviour/<method>``: the last recorded test episodes of the method's first seed, when the
  runs hold ``/episodes`` records (navigation paths).

The saved layout puts the means and bands on top, the per-seed curves and the table below.
A sweep still running is read up to each run's last flushed test (a run's tests, not its
iterations in flight); its table marks the runs that have no summary yet.

Methods are labelled by ``method.name``; runs whose configs differ otherwise (another env,
head_init, ...) get the differing keys added to the label.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from analysis.compare.blueprint import compare_blueprint
from analysis.compare.recording import build
from analysis.compare.runs import METRICS, Run, label_runs, load_run, run_dirs
from analysis.compare.table import aggregate, band, final_table

__all__ = [
    "METRICS",
    "Run",
    "aggregate",
    "band",
    "build",
    "compare_blueprint",
    "final_table",
    "label_runs",
    "load_run",
    "main",
    "run_dirs",
]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m analysis compare",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("paths", nargs="+", help="run directories and/or sweep directories")
    ap.add_argument(
        "-o", "--out", default="compare.rrd", help="recording to write (default: compare.rrd)"
    )
    ap.add_argument("--spawn", action="store_true", help="open it in the rerun viewer")
    ap.add_argument("--name", default=None, help="recording name (default: the paths)")
    a = ap.parse_args(argv)
    dirs = run_dirs(a.paths)
    runs = [r for r in map(load_run, dirs) if r is not None]
    if not runs:
        print(f"no run with a record under {', '.join(a.paths)}", file=sys.stderr)
        return 2
    info = build(runs, Path(a.out), name=a.name or "compare: " + ", ".join(a.paths))
    methods = "; ".join(f"{m}: seeds {', '.join(map(str, s))}" for m, s in info["methods"].items())
    print(
        f"{info['out']}: {info['runs']} runs ({info['finished']} finished) of "
        f"{len(info['methods'])} method(s): {methods}; {info['bytes']} bytes"
    )
    if info["duplicates"]:
        print(
            f"{len(info['duplicates'])} run(s) repeat the method and seed of another and were "
            f"left out: {', '.join(info['duplicates'])}"
        )
    if len(dirs) > len(runs):
        print(f"{len(dirs) - len(runs)} run(s) without a config record yet were skipped")
    if a.spawn:
        from dacorl.tracking.rerun_sink import _has_display
        from dacorl.tracking.rrd_compact import rerun_cli

        cli = rerun_cli()
        if cli is None or not _has_display():
            why = "no rerun executable found" if cli is None else "no display here"
            print(
                f"--spawn: {why}; open {info['out']} with `rerun` (or `make viewer-shot "
                f"RUN={info['out']}`)",
                file=sys.stderr,
            )
            return 1
        subprocess.Popen([cli, info["out"]], start_new_session=True)
    return 0
