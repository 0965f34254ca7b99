"""Golden summaries: short runs whose results pin the code version of the published runs.

A published campaign's runs stay valid while these summaries, minus timing and provenance
keys, are byte-identical; a change that alters one means re-running that method's runs at
the new commit (analysis/REPORT.md says which commit each table's runs came from).

Float32 results are bit-identical only on one kind of CPU, so each kind has its own set,
``tests/golden/<kind>/`` with a ``platform.json`` saying where it was recorded. A case passes
when its summary equals the case's file in one of the sets: a change of code changes every
kind's summary, so it still fails; a new kind of CPU fails until its set is recorded.

    .venv/bin/python tests/golden_runs.py            # compare, print the cases that differ
    .venv/bin/python tests/golden_runs.py --write    # results changed on purpose: record
    .venv/bin/python tests/golden_runs.py --add-cpu  # results unchanged, a new kind of CPU

``--write`` of a case removes that case from the other kinds' sets: they are stale until
someone records them on their CPU. ``--add-cpu`` keeps them; use it only at a commit whose
summaries match a recorded set on another CPU (CI's last green commit, say).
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
PLATFORM_FILE = "platform.json"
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


def platform_kind() -> tuple[str, dict[str, str]]:
    """This CPU's set name (model and torch's SIMD level, e.g. ``amd-epyc-avx2``) and its
    description."""
    import re

    from dacorl.provenance import cpu

    info = cpu()
    name = re.sub(r"[^a-z0-9]+", "-", f"{info['cpu']} {info['cpu_capability']}".lower())
    return name.strip("-"), info


def golden_texts(name: str) -> dict[str, str]:
    """Case ``name``'s recorded results text, by CPU kind."""
    return {
        d.name: (d / f"{name}.json").read_text()
        for d in sorted(GOLDEN.iterdir())
        if (d / PLATFORM_FILE).is_file() and (d / f"{name}.json").is_file()
    }


def matching_kind(name: str, text: str) -> str | None:
    """The CPU kind whose recorded summary of case ``name`` is ``text``, if one is."""
    return next((k for k, g in golden_texts(name).items() if g == text), None)


def write(name: str, text: str, keep_others: bool = False) -> None:
    """Record ``text`` as this CPU's summary of case ``name``; drop the other kinds' (stale)
    unless ``keep_others``."""
    import datetime

    kind, info = platform_kind()
    here = GOLDEN / kind
    here.mkdir(parents=True, exist_ok=True)
    if not (here / PLATFORM_FILE).exists():
        recorded = datetime.date.today().isoformat()
        (here / PLATFORM_FILE).write_text(json.dumps({**info, "recorded": recorded}, indent=1))
    for other in golden_texts(name):
        if other != kind and not keep_others:
            (GOLDEN / other / f"{name}.json").unlink()
            print(f"{name}: removed the {other} set's summary; record it again on that CPU")
    (here / f"{name}.json").write_text(text)


def compose(overrides: tuple[str, ...]):
    from dacorl.config import compose_config

    return compose_config([*SMOKE, *overrides])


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
    writing, adding = "--write" in argv, "--add-cpu" in argv
    names = [a for a in argv if not a.startswith("--")] or list(CASES)
    unknown = sorted(set(names) - set(CASES))
    if unknown:
        print(f"unknown case(s) {', '.join(unknown)}; cases are: {', '.join(sorted(CASES))}")
        return 2
    differ = []
    for name in names:
        text = run_case(name)
        if writing or adding:
            write(name, text, keep_others=adding)
        elif (kind := matching_kind(name, text)) is None:
            differ.append(name)
        else:
            print(f"{name}: identical to the {kind} set")
        if name in RESUMED and run_killed_then_resumed(name) != text:
            differ.append(name + " (killed and resumed)")
    print("differ: " + ", ".join(differ) if differ else f"{len(names)} golden cases identical")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
