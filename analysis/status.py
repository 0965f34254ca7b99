"""The sweep index: which jobs of a sweep are done, interrupted (and how far) or missing.

    python -m analysis status outputs/table1_navigation

It re-expands the sweep from the ``multirun.yaml`` Hydra wrote into the sweep directory (the
experiment's ``hydra.sweeper.params`` and the command-line overrides), composes each job's
config to find its run directory, and inspects that directory. The command it prints re-runs
the sweep with ``resume=true``: finished jobs are skipped, interrupted ones continue from their
checkpoint, missing ones start.
"""

from __future__ import annotations

import itertools
import json
import shlex
import time
from dataclasses import dataclass
from pathlib import Path

from omegaconf import OmegaConf

CONF = Path(__file__).resolve().parent.parent / "conf"


@dataclass
class Job:
    overrides: list[str]
    run_dir: Path
    state: str  # done | running | interrupted | missing
    progress: str = ""


def _job_overrides(multirun: Path) -> list[list[str]]:
    mr = OmegaConf.load(multirun)
    params = dict(OmegaConf.to_container(mr.hydra.sweeper.get("params") or {}, resolve=False))
    fixed: list[str] = []
    for o in mr.hydra.overrides.task:
        key, _, value = str(o).partition("=")
        if key.lstrip("+~") in params or ("," in value and not value.startswith("[")):
            params[key] = value  # the command line replaces the experiment's list
        else:
            fixed.append(str(o))
    keys = list(params)
    lists = [str(params[k]).split(",") for k in keys]
    return [fixed + [f"{k}={v}" for k, v in zip(keys, combo, strict=True)]
            for combo in itertools.product(*lists)]


def _progress(run_dir: Path, iterations: int | None) -> str:
    from dacorl.checkpoint import load_checkpoint
    from dacorl.tracking import read_run

    try:
        ck = load_checkpoint(run_dir)
    except Exception as e:  # noqa: BLE001 - a status report never fails on one bad run
        return f"checkpoint unusable: {e}"
    if ck is None:
        topics, _ = read_run(run_dir) if any(run_dir.glob("metrics*.mcap")) else ({}, {})
        done = topics.get("/train", [{}])[-1].get("global_iteration", 0) if topics else 0
        return f"no checkpoint yet; {done} iterations logged"
    ck = ck["run"]
    ipt = iterations or 1
    gi = ck["period"] * ipt + ck["iteration"] if iterations else None
    total = f"/{ck['transfer']['data'].shape[0] * ipt}" if iterations else ""
    return (f"checkpoint at period {ck['period'] + 1}, iteration {ck['iteration']}"
            + (f" (global {gi}{total})" if gi is not None else ""))


def sweep_status(sweep_dir: str | Path) -> tuple[list[Job], str]:
    """The jobs of the sweep in ``sweep_dir`` and the command that resumes or fills it."""
    from hydra import compose, initialize_config_dir

    from dacorl.config import register_configs

    sweep_dir = Path(sweep_dir)
    multirun = sweep_dir / "multirun.yaml"
    if not multirun.exists():
        raise FileNotFoundError(f"{multirun} not found: not a Hydra sweep directory")
    register_configs()
    jobs = []
    combos = _job_overrides(multirun)
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        for num, ov in enumerate(combos):
            cfg = compose(config_name="config", overrides=ov, return_hydra_config=True)
            OmegaConf.set_struct(cfg, False)
            cfg.hydra.job.num = num
            cfg.hydra.job.override_dirname = ",".join(ov)
            sub = OmegaConf.select(cfg, "hydra.sweep.subdir")
            run_dir = sweep_dir / str(sub)
            ipt = int(cfg.protocol.iterations_per_task)
            if (run_dir / "summary.json").exists():
                s = json.loads((run_dir / "summary.json").read_text())
                job = Job(ov, run_dir, "done", f"R_bar_ave {s['R_bar_ave']:.3f}")
            elif run_dir.exists():
                newest = max((p.stat().st_mtime for p in run_dir.glob("*")), default=0)
                state = "running" if time.time() - newest < 120 else "interrupted"
                job = Job(ov, run_dir, state, _progress(run_dir, ipt))
            else:
                job = Job(ov, run_dir, "missing")
            jobs.append(job)
    mr = OmegaConf.load(multirun)
    args = [str(o) for o in mr.hydra.overrides.task if not str(o).startswith("resume=")]
    args += [str(o) for o in mr.hydra.overrides.hydra if not str(o).startswith("hydra.mode")]
    cmd = "python launch/train.py -m " + " ".join(shlex.quote(a) for a in args)
    if any(j.state != "done" for j in jobs):
        cmd += " resume=true"
    else:
        cmd = ""
    return jobs, cmd


def main(sweep_dir: str) -> int:
    jobs, cmd = sweep_status(sweep_dir)
    counts: dict[str, int] = {}
    for j in jobs:
        counts[j.state] = counts.get(j.state, 0) + 1
        rel = j.run_dir.relative_to(Path(sweep_dir))
        print(f"{j.state:12s} {rel}  {j.progress}")
    print(", ".join(f"{n} {s}" for s, n in sorted(counts.items())) + f" of {len(jobs)} jobs")
    if cmd:
        print("to resume interrupted jobs and fill the missing ones:\n  " + cmd)
    else:
        print("sweep complete")
    return 0
