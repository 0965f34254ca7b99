"""Where the runs came from: ``provenance.md``, the commits (and whether the tree was clean)
that every run's summary records, per sweep and per group of tables."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pandas as pd

from analysis.select import Context
from analysis.style import MUJOCO, NAVIGATION


def _kind(dirty) -> str:
    d = str(dirty).lower()
    return "clean" if d == "false" else "dirty" if d == "true" else "unknown"


def _commits(r: pd.DataFrame) -> str:
    c = Counter(str(x)[:7] for x in r["commit"] if isinstance(x, str) and x)
    return ", ".join(f"{k} ({v})" for k, v in sorted(c.items())) or "-"


def _line(label: str, r: pd.DataFrame) -> str:
    k = Counter(_kind(x) for x in r["dirty"]) if "dirty" in r else Counter({"unknown": len(r)})
    return (
        f"| {label} | {len(r)} | {k['clean']} | {k['dirty']} | {k['unknown']} | "
        f"{_commits(r) if 'commit' in r else '-'} |"
    )


def provenance_markdown(ctx: Context) -> str:
    runs = ctx.runs
    out = [
        "# Where the runs came from",
        "",
        "Each run's summary records the commit it ran from and whether the working tree had "
        "uncommitted changes (*dirty*: the code that ran is not exactly that commit's). "
        "Commits are abbreviated; in brackets, how many runs.",
        "",
        "| runs | n | committed code (clean tree) | uncommitted code (dirty tree) | "
        "not recorded | commits |",
        "|:--|--:|--:|--:|--:|:--|",
    ]
    if runs.empty:
        return "\n".join(out + ["| (no runs) | 0 | 0 | 0 | 0 | - |", ""])
    for (sweep, protocol), r in runs.groupby(
        [runs["path"].str.split("/").str[0], runs["protocol"]], sort=True
    ):
        out.append(_line(f"{sweep} (`{protocol}`)", r))
    out.append(_line("**all**", runs))
    groups = [
        ("Tables I, IV-VI, VIII (navigation)", ctx.main_runs(NAVIGATION)),
        ("Tables II, IV-VI, VIII (MuJoCo)", ctx.main_runs(MUJOCO)),
        ("Table III, Fig. 9", ctx.contexts_runs(NAVIGATION)),
        ("Fig. 7", ctx.head_init_runs(NAVIGATION)),
    ]
    out += [
        "",
        "The runs each group of tables is made from (at its protocol):",
        "",
        "| tables | n | committed code (clean tree) | uncommitted code (dirty tree) | "
        "not recorded | commits |",
        "|:--|--:|--:|--:|--:|:--|",
    ]
    for label, (r, protocol) in groups:
        out.append(_line(f"{label} (`{protocol}`)", r))
    return "\n".join(out) + "\n"


def write_provenance(ctx: Context, out: Path) -> list[Path]:
    from dataclasses import replace

    p = out / "provenance.md"
    p.write_text(provenance_markdown(replace(ctx, missing={})))
    return [p]
