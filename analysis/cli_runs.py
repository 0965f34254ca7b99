"""What ``python -m analysis tables|figures|alphas`` read and report (:mod:`analysis.__main__`):
the runs (``--runs``, else outputs/, else the committed results), their :class:`Context`, and
the report of what is partial, repeated, unreadable or missing (``<out>/missing.txt``)."""

from __future__ import annotations

import os
from pathlib import Path

from analysis.detection import detection_results
from analysis.load import ID_COLUMNS, discover, load_runs
from analysis.results import PUBLISHED, is_results_dir, load_results
from analysis.select import Context
from analysis.style import ENVS

DEFAULT_RUNS = "outputs"


def _load(args, out: Path, cache: Path | None):
    """(runs or None, where they came from). ``--runs`` names a tree of run directories or a
    results directory; without it: outputs/, else (a fresh clone) the committed results."""
    if args.runs is not None:
        root = Path(args.runs)
        if is_results_dir(root):
            return load_results(root), str(root)
        return (load_runs(root, cache_dir=cache, exclude=[out]) if root.exists() else None), str(
            root
        )
    root = Path(DEFAULT_RUNS)
    if root.exists() and discover(root, exclude=[out]):
        return load_runs(root, cache_dir=cache, exclude=[out]), DEFAULT_RUNS
    if is_results_dir(PUBLISHED):
        rs = load_results(PUBLISHED)
        where = os.path.relpath(PUBLISHED)
        print(
            f"{DEFAULT_RUNS}/ holds no runs: using the committed results in {where}/ "
            f"({len(rs.runs)} runs; --runs DIR reads others)"
        )
        return rs, where
    return None, DEFAULT_RUNS


def _context(args, out: Path, need_runs: bool = True):
    cache = None if args.no_cache else Path(args.cache or out / ".cache")
    rs, where = _load(args, out, cache) if need_runs else (None, DEFAULT_RUNS)
    args.runs_used = where
    det = detection_results(list(ENVS), cache)
    runs = rs.runs if rs is not None else load_runs_empty()
    return rs, Context(
        runs=runs, defaults=det["defaults"], intervals=det["intervals"], protocol=args.protocol
    )


def load_runs_empty():
    import pandas as pd

    return pd.DataFrame(columns=[*ID_COLUMNS, "partial"])


def _report(rs, ctx: Context, out: Path, extra: list[str]) -> None:
    """Partial runs, duplicates, runs left out, and the sweep commands that fill what is
    missing (also written to <out>/missing.txt)."""
    lines = []
    if rs is not None and rs.duplicates:
        lines.append(
            f"{len(rs.duplicates)} run(s) repeat the config of another and were counted once:"
        )
        lines += [f"  {a} (same as {b})" for a, b in rs.duplicates]
    if rs is not None and rs.unreadable:
        lines.append(
            f"{len(rs.unreadable)} run directory(ies) hold no config yet (just "
            "started) and were skipped:"
        )
        lines += [f"  {p}" for p in rs.unreadable]
    if rs is not None and rs.broken:
        lines.append(f"{len(rs.broken)} run directory(ies) cannot be read and were left out:")
        lines += [f"  {p}: {why}" for p, why in rs.broken]
    variants = ctx.variants()
    if len(variants):
        lines.append(
            f"{len(variants)} run(s) have overrides that make them variants of their cell's "
            "experiment, and are in no main table, Table III or Fig. 7 (studies that vary "
            "those keys take them):"
        )
        lines += [f"  {r.path}: {r.departures}" for r in variants.itertuples()]
    for cell, paths in sorted(ctx.conflicts.items()):
        lines.append(
            f"{cell}: {len(paths)} runs of the same seed with configs that differ; left out "
            "of that cell (keep one of them in the runs tree):"
        )
        lines += [f"  {p}" for p in paths]
    if not ctx.runs.empty and ctx.runs["partial"].any():
        p = ctx.runs[ctx.runs["partial"]]
        lines.append(f"{len(p)} partial run(s), used up to what they hold (flagged with †):")
        lines += [f"  {r.path}: {r.status}" for r in p.itertuples()]
        lines.append("To redo them:")
        lines += [f"  {c}" for c in extra]
    cmds = ctx.commands()
    if cmds:
        lines.append("Missing cells/panels; these sweeps fill them:")
        lines += [f"  {c}" for c in cmds]
    else:
        lines.append("Nothing missing.")
    (out / "missing.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
