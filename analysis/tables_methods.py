"""The tables of methods: Tables I, II, IV, V, VI (one metric per method and env) and VIII
(interaction episodes per method)."""

from __future__ import annotations

import pandas as pd

from analysis.select import Context
from analysis.stats import make_cell
from analysis.style import BASELINES, ENV_LABELS, METHOD_LABELS, METHODS, MUJOCO, NAVIGATION
from analysis.table_model import Table, _cells, _paper


def _method_table(ctx: Context, pv: dict, number: int, envs, methods, metric: str,
                  caption: str, label: str, better: str, bold_top: int = 1) -> Table:
    runs, protocol = ctx.main_runs(envs)
    rows = [(m, METHOD_LABELS[m]) for m in methods]
    cols = [(e, ENV_LABELS[e]) for e in envs]
    cells = _cells(runs, rows, cols, "method", "env", metric)
    for (m, e), c in cells.items():
        if c is None:
            ctx.need_main(e, m, protocol)
    return Table(number, caption, label, "Task", rows, cols, cells,
                 _paper(pv[f"table{number}"], rows, cols), protocol, better, bold_top,
                 metric=metric, notes=_sequence_notes(ctx, runs, envs))


def _sequence_notes(ctx: Context, runs: pd.DataFrame, envs) -> list[str]:
    """Say so when an env's runs trained on a shorter task sequence than its default."""
    notes = []
    for e in envs:
        d = ctx.defaults.get(e)
        if d is None or runs.empty:
            continue
        n = sorted({int(x) for x in runs.loc[runs["env"] == e, "num_tasks"] if pd.notna(x)})
        full = int(d["tasks"]["num_tasks"])
        if n and n != [full]:
            notes.append(f"{ENV_LABELS[e]}: runs on the first {'/'.join(map(str, n))} of the "
                         f"{full} tasks of the sequence (tasks.num_tasks), not the whole "
                         "sequence")
    return notes


def table8(ctx: Context, pv: dict) -> Table:
    runs, protocol = ctx.main_runs(NAVIGATION + MUJOCO)
    rows = [(m, METHOD_LABELS[m]) for m in BASELINES]
    cols = [("context_detection", "Context Detection"), ("policy_learning", "Policy Learning"),
            ("total", "Total")]
    cells = {}
    for m, _ in rows:
        sub = runs[runs["method"] == m] if not runs.empty else runs
        for c, _ in cols:
            cell = make_cell(sub[f"episodes_{c}"], sub["seed"], sub["partial"],
                             sub["path"]) \
                if len(sub) else None
            cells[(m, c)] = cell if cell is not None and cell.n else None
        if not len(sub):
            for e in NAVIGATION:
                ctx.need_main(e, m, protocol)
    t = Table(8, "Statistics of agent-environment interaction episodes in the training process "
                 "of all methods", "table:sample_efficiency", "Methods", rows, cols, cells,
              _paper(pv["table8"], rows, cols), protocol, None, kind="count", no_bold=(),
              rule_before=("cdkd",))
    if not runs.empty:
        extra = runs.groupby("method")[["episodes_test_selection", "episodes_evaluation"]].mean()
        parts = [f"{METHOD_LABELS[m]} {extra.loc[m].iloc[0]:,.0f} + "
                 f"{extra.loc[m].iloc[1]:,.0f}" for m in METHODS if m in extra.index]
        t.notes.append("Not counted by the paper (test-time policy selection + evaluation "
                       "episodes per run): " + "; ".join(parts) + ".")
    return t
