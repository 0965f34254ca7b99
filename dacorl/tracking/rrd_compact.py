"""Compacting a finished ``.rrd``: ``rerun rrd optimize`` merges the many small chunks a run
flushes (one set per test) into a few large ones: a tenth of the size, and a file the viewer
loads in seconds. Atomic: the optimized copy is written beside the file, verified, then renamed
over it; on any failure the original stays as it was."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

TIMEOUT_S = 300.0


def rerun_cli() -> str | None:
    """The ``rerun`` executable next to this interpreter, else on PATH."""
    exe = Path(sys.executable).with_name("rerun")
    return str(exe) if exe.exists() else shutil.which("rerun")


def compact_rrd(path: str | os.PathLike, *, verify: bool = True) -> tuple[bool, str]:
    """(done, what happened) for ``path``; never raises."""
    path = Path(path)
    cli = rerun_cli()
    if cli is None:
        return False, "no rerun executable found; file left as written"
    tmp = path.with_name(path.name + ".optimizing")  # not *.rrd: never taken for a part
    env = {**os.environ, "RERUN_ANALYTICS": "off"}
    steps = [[cli, "rrd", "optimize", str(path), "-o", str(tmp)]]
    if verify:
        steps.append([cli, "rrd", "verify", str(tmp)])
    try:
        for cmd in steps:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S, env=env)
            if p.returncode != 0:
                tail = (p.stderr or p.stdout).strip().splitlines()[-1:] or [""]
                return False, f"`rerun rrd {cmd[2]}` failed ({tail[0]}); file left as written"
        before = path.stat().st_size
        os.replace(tmp, path)
        return True, f"compacted {before} -> {path.stat().st_size} bytes"
    except (OSError, subprocess.SubprocessError) as e:
        return False, f"compaction failed ({e}); file left as written"
    finally:
        tmp.unlink(missing_ok=True)


def compact_finished(paths: list[Path]) -> int:
    """Compact the ``run.rrd`` of each finished run given (a run directory, or a tree of
    them); one line each; 1 if any could not be done. A run still going (no ``summary.json``,
    or its directory locked) is left alone: compacting a file its writer still appends to
    would lose what it writes next."""
    from dacorl.runlock import RunDirInUse, RunLock

    rc = 0
    files = sorted(f for p in paths for f in ([p] if p.name == "run.rrd" else p.rglob("run.rrd")))
    for f in files:
        if not (f.parent / "summary.json").exists():
            print(f"skipped: {f}: the run has not finished")
            continue
        try:
            with RunLock(f.parent):
                done, what = compact_rrd(f)
        except RunDirInUse:
            print(f"skipped: {f}: its run directory is in use")
            continue
        print(f"{f}: {what}")
        rc |= not done
    return rc


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(
        prog="python -m dacorl.tracking.rrd_compact",
        description="Compact the run.rrd of finished runs (those written before the sink "
        "compacted on close, or whose compaction failed).",
    )
    ap.add_argument("paths", nargs="+", type=Path, help="run directories, trees of them, or files")
    sys.exit(compact_finished(ap.parse_args().paths))
