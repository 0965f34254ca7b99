"""The tables of methods: Tables I, II, IV, V, VI (one metric per method and env) and VIII
(interaction episodes per method)."""

from __future__ import annotations

import pandas as pd

from analysis.select import Context
from analysis.stats import make_cell
from analysis.style import BASELINES, ENV_LABELS, METHOD_LABELS, MUJOCO, NAVIGATION
from analysis.table_model import Table, _cells, _paper


def _method_table(
    ctx: Context,
    pv: dict,
    number: int,
    envs,
    methods,
    metric: str,
    caption: str,
    label: str,
    better: str,
    bold_top: int = 1,
) -> Table:
    runs, protocol = ctx.main_runs(envs)
    rows = [(m, METHOD_LABELS[m]) for m in methods]
    cols = [(e, ENV_LABELS[e]) for e in envs]
    cells = _cells(runs, rows, cols, "method", "env", metric)
    for (m, e), c in cells.items():
        if c is None:
            ctx.need_main(e, m, protocol)
    notes = _sequence_notes(ctx, runs, envs) + _left_out_notes(ctx, cells, protocol)
    return Table(
        number,
        caption,
        label,
        "Task",
        rows,
        cols,
        cells,
        _paper(pv[f"table{number}"], rows, cols),
        protocol,
        better,
        bold_top,
        metric=metric,
        notes=notes,
    )


def _left_out_notes(ctx: Context, cells: dict, protocol: str) -> list[str]:
    """Say so where a missing cell's method and env have runs at this protocol that the
    cell does not take (DaCoRL at another alpha, variants, seeds run twice): "missing" there
    means no run at the cell's settings, not no run at all."""
    r = ctx.runs
    if r.empty:
        return []
    found: dict[str, list[str]] = {}
    for (m, e), c in cells.items():
        if c is None:
            n = int(((r["method"] == m) & (r["env"] == e) & (r["protocol"] == protocol)).sum())
            if n:
                found.setdefault(m, []).append(f"{ENV_LABELS[e]} ({n})")
    return [
        f"*missing* {METHOD_LABELS[m]} on {', '.join(where)}: the runs at protocol `{protocol}` "
        "(how many in brackets) are not at the cell's settings (another tasks.seed, head init "
        "or alpha than the env's default, overrides, or a seed run twice) and are left out; "
        "runs.csv lists them, missing.txt the variants and seed conflicts."
        for m, where in found.items()
    ]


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
            notes.append(
                f"{ENV_LABELS[e]}: runs on the first {'/'.join(map(str, n))} of the "
                f"{full} tasks of the sequence (tasks.num_tasks), not the whole "
                "sequence"
            )
    return notes


#: Table VIII's columns: the paper's three, then what the paper does not count
COUNT_COLUMNS = (
    ("context_detection", "Context Detection"),
    ("policy_learning", "Policy Learning"),
    ("total", "Total"),
    ("test_selection", "Test-time selection"),
    ("evaluation", "Evaluation"),
)


def table8(ctx: Context, pv: dict) -> Table:
    """Episodes per run, one block of rows per env and task-sequence length T (counts scale
    with T and with the protocol's iterations per task, so no block pools runs of two)."""
    runs, protocol = ctx.main_runs(NAVIGATION + MUJOCO)
    rows, cells, paper, firsts = [], {}, {}, []
    for e in NAVIGATION + MUJOCO:
        sub_e = runs[runs["env"] == e] if not runs.empty else runs
        ts = sorted({int(x) for x in sub_e["num_tasks"] if pd.notna(x)}) if len(sub_e) else []
        d = ctx.defaults.get(e)
        if not ts:
            ts = [int(d["tasks"]["num_tasks"])] if d is not None else [50]
        for T in ts:
            firsts.append(f"{e}/T{T}/{BASELINES[0]}")
            for m in BASELINES:
                key = f"{e}/T{T}/{m}"
                rows.append((key, f"{ENV_LABELS[e]}, T={T}: {METHOD_LABELS[m]}"))
                sub = (
                    sub_e[(sub_e["method"] == m) & (sub_e["num_tasks"] == T)]
                    if len(sub_e)
                    else sub_e
                )
                for c, _ in COUNT_COLUMNS:
                    cell = (
                        make_cell(sub[f"episodes_{c}"], sub["seed"], sub["partial"], sub["path"])
                        if len(sub)
                        else None
                    )
                    cells[(key, c)] = cell if cell is not None and cell.n else None
                    paper[(key, c)] = pv["table8"].get(m, {}).get(c)
                if not len(sub):
                    ctx.need_main(e, m, protocol)
    t = Table(
        8,
        "Statistics of agent-environment interaction episodes in the training process "
        "of all methods",
        "table:sample_efficiency",
        "Methods",
        rows,
        list(COUNT_COLUMNS),
        cells,
        paper,
        protocol,
        None,
        kind="count",
        no_bold=(),
        rule_before=tuple(firsts[1:]),
    )
    t.notes.append(
        "One block of rows per env and task-sequence length T (tasks.num_tasks): "
        "episode counts scale with T and with the protocol's iterations per task, "
        "so only blocks at protocol `paper` with T=50 compare with the paper's "
        "column (which is the same for every env). Test-time selection (exploring "
        "each test task to choose a head) and evaluation episodes are not counted "
        "by the paper ('-')."
    )
    return t
