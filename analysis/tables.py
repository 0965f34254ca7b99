"""Tables I-VIII of the paper: built from the runs, written as Markdown, LaTeX and CSV.

Every table comes in the paper's layout (rows, columns, bold best value), with the paper's
value beside ours in a second view, and a CSV holding, for every cell, the mean, the std, the
number of seeds and a 95% Student t interval of the mean (:mod:`analysis.stats`).

The pieces: :mod:`analysis.table_model` (a table as data), :mod:`analysis.tables_methods`
(Tables I, II, IV-VI, VIII), :mod:`analysis.tables_contexts` (Tables III, VII),
:mod:`analysis.table_text` (cell text), :mod:`analysis.table_writers` and
:mod:`analysis.table7_writers` (Markdown, LaTeX, CSV). Their names stay importable from here.
"""

from __future__ import annotations

from pathlib import Path

from analysis.select import Context, rerun_command
from analysis.style import BASELINES, METHODS, MUJOCO, NAVIGATION
from analysis.table7_writers import _across_seeds, _interval_latex, _interval_markdown
from analysis.table_model import NA, PAPER_VALUES, ROMAN, Table, _cells, _paper, load_paper_values
from analysis.table_text import (
    _alpha,
    _bold_set,
    _count,
    _decades,
    _f,
    _num,
    _paper_text,
    _plain,
    _range,
    _text,
)
from analysis.table_writers import CSV_FIELDS, _partial_paths, to_csv, to_latex, to_markdown
from analysis.tables_contexts import table3, table7
from analysis.tables_methods import _method_table, _sequence_notes, table8

__all__ = [
    "CSV_FIELDS",
    "NA",
    "PAPER_VALUES",
    "ROMAN",
    "Table",
    "build_tables",
    "load_paper_values",
    "partial_commands",
    "table3",
    "table7",
    "table8",
    "to_csv",
    "to_latex",
    "to_markdown",
    "write_tables",
]
#: private helpers the tests (and older scripts) import from here
_REEXPORTED = (
    _across_seeds,
    _alpha,
    _bold_set,
    _cells,
    _count,
    _decades,
    _f,
    _interval_latex,
    _interval_markdown,
    _method_table,
    _num,
    _paper,
    _paper_text,
    _partial_paths,
    _plain,
    _range,
    _sequence_notes,
    _text,
)


def build_tables(ctx: Context) -> list[Table]:
    pv = load_paper_values()
    t1, t2 = _return_tables(ctx, pv)
    t4, t5, t6 = _sequence_tables(ctx, pv)
    return [t1, t2, table3(ctx, pv), t4, t5, t6, table7(ctx, pv), table8(ctx, pv)]


def _return_tables(ctx: Context, pv: dict) -> list[Table]:
    """Tables I and II: R_bar_ave of every method, navigation then MuJoCo."""
    t1 = _method_table(
        ctx,
        pv,
        1,
        NAVIGATION,
        METHODS,
        "R_bar_ave",
        "Numerical results of $\\bar{\\mathcal{R}}_{ave}$ of all methods in the Navigation tasks",
        "table:navi_performance",
        "max",
    )
    t2 = _method_table(
        ctx,
        pv,
        2,
        MUJOCO,
        METHODS,
        "R_bar_ave",
        "Numerical results of $\\bar{\\mathcal{R}}_{ave}$ of all methods in the "
        "MuJoCo Locomotion tasks",
        "table:mujoco_performance",
        "max",
    )
    return [t1, t2]


def _sequence_tables(ctx: Context, pv: dict) -> list[Table]:
    """Tables IV-VI: initial performance, generalization and forgetting on every env."""
    envs = NAVIGATION + MUJOCO
    t4 = _method_table(
        ctx,
        pv,
        4,
        envs,
        BASELINES,
        "initial_performance",
        "Numerical results in terms of the average initial performance over all "
        "sequential tasks during training in the robot Navigation and MuJoCo "
        "Locomotion tasks",
        "table:Forward_Transfer",
        "max",
    )
    t5 = _method_table(
        ctx,
        pv,
        5,
        envs,
        BASELINES,
        "generalization",
        "Numerical results in terms of the average test return over 50 "
        "different tasks that have not been seen during training in robot "
        "Navigation and MuJoCo Locomotion tasks",
        "table:Generalization",
        "max",
    )
    t6 = _method_table(
        ctx,
        pv,
        6,
        envs,
        BASELINES,
        "forgetting",
        "Numerical results in terms of the average forgetting performance over "
        "all sequential tasks during training in the robot Navigation and MuJoCo "
        "Locomotion tasks (the top two are in bold)",
        "table:Forgetting",
        "min",
        bold_top=2,
    )
    return [t4, t5, t6]


def write_tables(ctx: Context, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for t in build_tables(ctx):
        for ext, fn in (("md", to_markdown), ("tex", to_latex), ("csv", to_csv)):
            p = out / f"{t.name}.{ext}"
            p.write_text(fn(t, ctx))
            written.append(p)
    from analysis.aggregate import write_aggregate
    from analysis.claims import write_claims
    from analysis.provenance import write_provenance
    from analysis.sensitivity import write_sensitivity
    from analysis.settings import write_settings

    return (
        written
        + write_sensitivity(ctx, out)
        + write_claims(ctx, load_paper_values(), out)
        + write_aggregate(ctx, out)
        + write_provenance(ctx, out)
        + write_settings(ctx, out)
    )


def partial_commands(ctx: Context) -> list[str]:
    if ctx.runs.empty:
        return []
    return sorted({rerun_command(row) for _, row in ctx.runs[ctx.runs["partial"]].iterrows()})
