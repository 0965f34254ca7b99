"""Golden summaries: short runs whose results pin the code version of the published runs.

A published campaign's runs stay valid while these summaries, minus timing and provenance
keys, are byte-identical; a change that alters one means re-running that method's runs at
the new commit (analysis/REPORT.md says which commit each table's runs came from).

    .venv/bin/python tests/golden_runs.py            # compare, print the cases that differ
    .venv/bin/python tests/golden_runs.py --write    # rewrite tests/golden/*.json (on purpose)
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# run as a script, sys.path[0] is tests/, whose dacorl/ (the tests of dacorl) would shadow the
# package
sys.path.insert(0, str(ROOT))
GOLDEN = ROOT / "tests" / "golden"
#: keys that say when, where and by which code a run ran, not what it computed
NOT_RESULTS = ("wall_time_s", "git", "versions", "resumed_parts")
SMOKE = ("protocol=smoke", "tracking.rerun=false", "progress=false")
METHODS = ("naive", "crlunsup_ewc", "cdkd", "llirl", "dacorl", "oracle")
#: case name -> overrides: every method on a navigation and a MuJoCo family, DaCoRL with each
#: head init; RESUMED cases are also run killed (SIGKILL) and resumed, to the same summary
CASES: dict[str, tuple[str, ...]] = {
    **{f"navigation_type1-{m}": ("env=navigation_type1", f"method={m}") for m in METHODS},
    **{f"hopper-{m}": ("env=hopper", f"method={m}") for m in METHODS},
    **{
        f"navigation_type1-dacorl-{h}": ("env=navigation_type1", "method=dacorl", f"head_init={h}")
        for h in ("random", "random_head")
    },
}
RESUMED = (
    "navigation_type1-dacorl",
    "navigation_type1-crlunsup_ewc",
    "navigation_type1-cdkd",
    "navigation_type1-llirl",
    "hopper-dacorl",
)


def compose(overrides: tuple[str, ...]):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from dacorl.config import register_configs

    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = hydra_compose("config", overrides=[*SMOKE, *overrides])
    GlobalHydra.instance().clear()
    return cfg


def results_text(summary: dict) -> str:
    """The summary's results as canonical JSON text (what the golden files hold)."""
    kept = {k: v for k, v in summary.items() if k not in NOT_RESULTS}
    return json.dumps(kept, indent=1, sort_keys=True) + "\n"


def run_case(name: str) -> str:
    from dacorl.runner import run

    with tempfile.TemporaryDirectory() as d:
        return results_text(run(compose(CASES[name]), Path(d) / "run"))


def run_killed_then_resumed(name: str) -> str:
    """Run the case in a subprocess, SIGKILL it once its checkpoint holds a test, resume it with
    ``resume=true``; return the resumed run's results text (the uninterrupted case's, if
    resuming is exact)."""
    import os
    import signal
    import subprocess
    import time

    from dacorl.checkpoint import CheckpointError, load_checkpoint

    train = ROOT / "launch" / "train.py"
    with tempfile.TemporaryDirectory() as d:
        run_dir = Path(d) / "run"
        cmd = [sys.executable, str(train), *SMOKE, *CASES[name], f"hydra.run.dir={run_dir}"]
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        proc = subprocess.Popen(
            cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        deadline = time.time() + 300
        while proc.poll() is None and time.time() < deadline:
            try:
                state = load_checkpoint(run_dir)
                if state is not None and state["run"]["n_tests"] >= 1:
                    break
            except (CheckpointError, OSError, EOFError):
                pass
            time.sleep(0.02)
        if proc.poll() is not None:
            raise RuntimeError(f"{name}: the run ended before it could be killed")
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        subprocess.run(
            [*cmd, "resume=true"], cwd=ROOT, env=env, check=True, capture_output=True, timeout=300
        )
        summary = json.loads((run_dir / "summary.json").read_text())
        if summary.get("resumed_parts") != 1:
            raise RuntimeError(
                f"{name}: the resumed run has resumed_parts {summary.get('resumed_parts')}, not 1"
            )
        return results_text(summary)


def main(argv: list[str]) -> int:
    write = "--write" in argv
    names = [a for a in argv if not a.startswith("--")] or list(CASES)
    differ = []
    for name in names:
        text, file = run_case(name), GOLDEN / f"{name}.json"
        if write:
            file.write_text(text)
        elif not file.exists() or file.read_text() != text:
            differ.append(name)
        if name in RESUMED and run_killed_then_resumed(name) != text:
            differ.append(name + " (killed and resumed)")
    print("differ: " + ", ".join(differ) if differ else f"{len(names)} golden cases identical")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
