"""Regenerate the analysis fixtures: tiny real runs and the tables made from them.

    .venv/bin/python tests/make_fixtures.py            # navigation, every method that exists
    .venv/bin/python tests/make_fixtures.py --mujoco   # also the MuJoCo envs (slower)

Runs the experiment sweeps of conf/experiment/ at protocol=smoke with tiny overrides (3 tasks,
2 iterations each, one test episode) into tests/fixtures/runs/<experiment>/..., keeps only
metrics.mcap and summary.json of each run (kilobytes), cuts one run short to stand for a
crashed one, then writes tests/fixtures/golden/tables/ with ``python -m analysis tables``.
Rerun it whenever the run format or the analysis output changes on purpose, and commit both.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

import yaml

from dacorl.registry import PAPER_METHODS

REPO = Path(__file__).resolve().parent.parent
FIXTURES = REPO / "tests" / "fixtures"
RUNS = FIXTURES / "runs"
GOLDEN = FIXTURES / "golden" / "tables"
KEEP = {"metrics.mcap", "summary.json"}
SEEDS = "0,1"
TINY = [
    "protocol=smoke",
    "tasks.num_tasks=3",
    "tasks.num_unseen=3",
    "protocol.iterations_per_task=2",
    "protocol.eval_every=1",
    "eval.episodes=1",
    "eval.generalization_episodes=1",
    "progress=false",
]
NAVIGATION = ("navigation_type1", "navigation_type2", "navigation_type3")
MUJOCO = ("hopper", "halfcheetah", "ant")
METHODS = PAPER_METHODS
PARTIAL = ("table1_navigation", "env=navigation_type1", "method=dacorl", "seed=2")


def existing_methods() -> list[str]:
    """Methods with an option file that the platform can build."""
    return [m for m in METHODS if (REPO / "conf/method" / f"{m}.yaml").exists()]


def tiny_overrides() -> list[str]:
    from dacorl.config import TrackingConfig

    extra = []
    fields = TrackingConfig.__dataclass_fields__
    if "rerun" in fields:
        extra.append("tracking.rerun=false")  # a run.rrd is megabytes
    return TINY + extra


def sweep(experiment: str, *overrides: str) -> None:
    cmd = [
        sys.executable,
        "launch/train.py",
        "-m",
        f"+experiment={experiment}",
        *tiny_overrides(),
        *overrides,
        f"hydra.sweep.dir={RUNS.relative_to(REPO)}/{experiment}",
    ]
    print("+", " ".join(cmd[1:]), flush=True)
    subprocess.run(cmd, cwd=REPO, check=True, stdout=subprocess.DEVNULL)


def prune() -> None:
    """Keep what the analysis reads; everything else (logs, .hydra, checkpoints) goes."""
    for p in sorted(RUNS.rglob("*"), key=lambda p: len(p.parts), reverse=True):
        if p.is_file() and p.name not in KEEP:
            p.unlink()
        elif p.is_dir() and not any(p.iterdir()):
            p.rmdir()
    for p in RUNS.rglob(".hydra"):
        shutil.rmtree(p)


def cut_short(run_dir: Path) -> None:
    """Make a finished run look like one killed mid-way: no summary, the MCAP cut inside its
    data (the footer and the last chunks lost)."""
    (run_dir / "summary.json").unlink()
    mcap = run_dir / "metrics.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) * 55 // 100])


def table3_alphas(experiment: str) -> str:
    """The first and fourth alpha of the sweep: two different K_T even with 3 tasks."""
    cfg = yaml.safe_load((REPO / "conf/experiment" / f"{experiment}.yaml").read_text())
    alphas = str(cfg["hydra"]["sweeper"]["params"]["context.alpha"]).split(",")
    return ",".join([alphas[0], alphas[min(3, len(alphas) - 1)]])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--mujoco", action="store_true", help="also run the MuJoCo envs")
    ap.add_argument(
        "--golden-only",
        action="store_true",
        help="keep the runs, only rewrite the golden tables from them",
    )
    args = ap.parse_args()
    if args.golden_only:
        return write_golden()
    methods = ",".join(existing_methods())
    print(f"methods: {methods}")
    shutil.rmtree(RUNS, ignore_errors=True)
    RUNS.mkdir(parents=True)

    navs = [e for e in NAVIGATION if (REPO / "conf/env" / f"{e}.yaml").exists()]
    sweep("table1_navigation", f"env={','.join(navs)}", f"method={methods}", f"seed={SEEDS}")
    if args.mujoco:
        mj = [e for e in MUJOCO if (REPO / "conf/env" / f"{e}.yaml").exists()]
        if mj:
            sweep("table2_mujoco", f"env={','.join(mj)}", f"method={methods}", f"seed={SEEDS}")
    for env in navs:
        exp = f"table3_contexts_type{env[-1]}"
        sweep(exp, f"context.alpha={table3_alphas(exp)}", f"seed={SEEDS}")
    sweep("fig7_head_init", "env=navigation_type1", f"seed={SEEDS}")
    # a third seed of one cell, then cut short: a crashed run in a cell of finished ones
    sweep(PARTIAL[0], *PARTIAL[1:])
    prune()
    cut_short(RUNS / "table1_navigation/smoke/navigation_type1/dacorl/seed2")

    size = sum(p.stat().st_size for p in RUNS.rglob("*") if p.is_file())
    print(f"{sum(1 for _ in RUNS.rglob('metrics.mcap'))} runs, {size / 1024:.0f} KiB")
    write_golden()


def write_golden() -> None:
    shutil.rmtree(GOLDEN, ignore_errors=True)
    subprocess.run(
        [
            sys.executable,
            "-m",
            "analysis",
            "tables",
            "--runs",
            str(RUNS),
            "--out",
            str(GOLDEN),
            "--no-cache",
        ],
        cwd=REPO,
        check=True,
    )


if __name__ == "__main__":
    main()
