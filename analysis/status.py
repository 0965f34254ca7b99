"""The sweep index: which jobs of a sweep are done, interrupted (and how far) or missing.

    python -m analysis status outputs/table1_navigation

It re-expands the sweep from the ``multirun.yaml`` Hydra wrote into the sweep directory (the
experiment's ``hydra.sweeper.params`` and the command-line overrides), composes each job's
config to find its run directory, and inspects that directory. The command it prints re-runs
the sweep with ``resume=true``: finished jobs are skipped, interrupted ones continue from their
checkpoint, missing ones start. Hydra rewrites ``multirun.yaml`` at every launch; runs of
earlier launches into the same directory are listed after it (:func:`earlier_launches`).
"""

from __future__ import annotations

import itertools
import json
import shlex
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from omegaconf import OmegaConf

CONF = Path(__file__).resolve().parent.parent / "conf"


@dataclass
class Job:
    overrides: list[str]
    run_dir: Path
    state: str  # done | broken | running | interrupted | missing
    progress: str = ""


def _job_overrides(multirun: Path) -> list[list[str]]:
    """The overrides of each job, in Hydra's job order (what its basic sweeper does): the
    experiment's ``hydra.sweeper.params``, then the command line's overrides (a key given
    again replaces the experiment's list in place), expanded into their product. A sweep
    given entirely on the command line has no params."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    mr = OmegaConf.load(multirun)
    params = mr.hydra.sweeper.get("params")
    params = OmegaConf.to_container(params, resolve=False) if params is not None else {}
    lines = [f"{k}={v}" for k, v in params.items()]
    lines += [str(o) for o in mr.hydra.overrides.task]
    by_key: dict[str, list[str]] = {}
    for o in OverridesParser.create().parse_overrides(lines):
        key = o.get_key_element()
        if o.is_sweep_override():
            by_key[key] = [f"{key}={v}" for v in o.sweep_string_iterator()]
        else:
            by_key[key] = [f"{key}={o.get_value_element_as_str()}"]
    return [list(combo) for combo in itertools.product(*by_key.values())]


def _summary_state(path: Path) -> tuple[str, str]:
    """("done", R_bar_ave) for a valid summary.json, else ("broken", why)."""
    from analysis.schema import summary_problem

    try:
        s = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        return "broken", f"summary.json: not valid JSON ({type(e).__name__}: {e})"
    problem = summary_problem(s)
    if problem is not None:
        return "broken", f"summary.json: {problem}"
    return "done", f"R_bar_ave {s['R_bar_ave']:.3f}"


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
    return f"checkpoint at period {ck['period'] + 1}, iteration {ck['iteration']}" + (
        f" (global {gi}{total})" if gi is not None else ""
    )


def _state(run_dir: Path, ipt: int | None) -> tuple[str, str]:
    """A run directory's state and how far it got."""
    if (run_dir / "summary.json").exists():
        return _summary_state(run_dir / "summary.json")
    if run_dir.exists():
        newest = max((p.stat().st_mtime for p in run_dir.glob("*")), default=0)
        state = "running" if time.time() - newest < 120 else "interrupted"
        return state, _progress(run_dir, ipt)
    return "missing", ""


def started_runs(root: str | Path) -> list[tuple[Path, dict]]:
    """Every run directory under ``root`` that has started, with its config: the
    ``run_identity.json`` a run writes when it starts, read as plain JSON (one unreadable is
    left out)."""
    from dacorl.identity import IDENTITY

    out = []
    for ident in sorted(Path(root).rglob(IDENTITY)):
        try:
            cfg = json.loads(ident.read_text()).get("config") or {}
        except (OSError, ValueError):
            continue
        out.append((ident.parent, cfg))
    return out


def earlier_launches(sweep_dir: str | Path, known: set[Path]) -> list[Job]:
    """Run directories in ``sweep_dir`` that the last launch's ``multirun.yaml`` does not list:
    Hydra rewrites that file at every launch, so jobs of earlier launches into the same sweep
    directory (several ``-m`` commands, ``launch/campaign_lanes.sh``'s one-job launches) are
    found by :func:`started_runs`. Their overrides come from their ``.hydra/overrides.yaml``
    (plain YAML)."""
    from analysis.departures import read_overrides

    known = {p.resolve() for p in known}
    jobs = []
    for run_dir, cfg in started_runs(sweep_dir):
        if run_dir.resolve() in known:
            continue
        ov = [o for o in read_overrides(run_dir) or [] if not o.startswith("resume=")]
        ipt = (cfg.get("protocol") or {}).get("iterations_per_task")
        jobs.append(Job(ov, run_dir, *_state(run_dir, int(ipt) if ipt else None)))
    return jobs


def resume_command(job: Job, sweep_dir: Path) -> str:
    """The command that continues one job of an earlier launch into ``sweep_dir``."""
    args = [*job.overrides, f"hydra.sweep.dir={sweep_dir}", "resume=true"]
    return "python launch/train.py -m " + " ".join(shlex.quote(a) for a in args)


def sweep_status(sweep_dir: str | Path) -> tuple[list[Job], str]:
    """The jobs of the sweep in ``sweep_dir`` (its last launch's) and the command that resumes
    or fills it."""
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
            cfg.hydra.job.override_dirname = ",".join(sorted(ov))
            sub = OmegaConf.select(cfg, "hydra.sweep.subdir")
            run_dir = sweep_dir / str(sub)
            ipt = int(cfg.protocol.iterations_per_task)
            jobs.append(Job(ov, run_dir, *_state(run_dir, ipt)))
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
    try:
        jobs, cmd = sweep_status(sweep_dir)
    except FileNotFoundError as e:  # not a sweep directory: one line, no traceback
        print(f"python -m analysis status: {e}", file=sys.stderr)
        return 2
    counts: dict[str, int] = {}
    for j in jobs:
        counts[j.state] = counts.get(j.state, 0) + 1
        rel = j.run_dir.relative_to(Path(sweep_dir))
        print(f"{j.state:12s} {rel}  {j.progress}")
    print(", ".join(f"{n} {s}" for s, n in sorted(counts.items())) + f" of {len(jobs)} jobs")
    if counts.get("broken"):
        print(
            f"{counts['broken']} job(s) hold a summary.json that is not a finished run's "
            "(resume=true leaves them as they are): look at them with "
            "python -m dacorl.tracking.check RUN_DIR"
        )
    if cmd:
        print("to resume interrupted jobs and fill the missing ones:\n  " + cmd)
    else:
        print("sweep complete")
    earlier = earlier_launches(sweep_dir, {j.run_dir for j in jobs})
    if earlier:
        print(
            f"\n{len(earlier)} run(s) of earlier launches into this directory "
            "(multirun.yaml lists the last launch's jobs only):"
        )
        for j in earlier:
            print(f"{j.state:12s} {j.run_dir.relative_to(Path(sweep_dir))}  {j.progress}")
        for j in earlier:
            if j.state == "interrupted":
                print("  to resume it: " + resume_command(j, Path(sweep_dir)))
    return 0
